r"""Wall aerodynamics: what the tunnel walls do to the swinging load.

Four models, chosen by name with :func:`make_wall_model`:

``none`` (code 0)
    No walls: zero force (Cases 1 and 3).
``paper`` (code 1)
    The paper's model, reproduced as written (see below).
``images`` (code 2)
    The exact infinite image series of a 2-D doublet between two parallel walls, in
    closed form, with the force from the Lagally/Blasius theorem.
``images-N`` (code 3)
    The same series truncated to its first N images (N even, so the image system stays
    symmetric): ``images-2`` is the paper's two mirror doublets with the exact force.

The codes match ``WallForce.msg`` (MODEL_NONE, MODEL_PAPER, MODEL_IMAGES,
MODEL_IMAGES_TRUNCATED).

Frame and signs
---------------
The flow is 2-D in the horizontal plane: stream U along +x, walls at ``y = +h/2``
(the "positive" wall) and ``y = -h/2`` with ``h = tunnel_width_m``, the body centre
at ``y = c = l sin(theta)``. Forces are along +y; ``pivot_moment_n_m = l cos(theta) F``
is positive when it drives theta up. ``stiffness_n_per_m`` is ``dF/dy``: the walls
pull the body toward the nearer wall, so ``dF/dy > 0`` near the centre, a *negative
spring* (spring constant ``-dF/dy < 0``) that lowers the swing frequency slightly.

The body and its equivalent radius
----------------------------------
The 2-D body is the box's planform section, L along the stream by w across it,
extruded over the box height H. It is represented by a doublet of strength
``mu = U a^2`` (a circular cylinder of radius a in a uniform stream has exactly this
far field, complex potential ``w = U (z + a^2 / z)``). The equivalent radius is, unless
``equivalent_radius_m`` is given, the radius of the circle with the section's area,

    a = sqrt(L w / pi).

Why this choice: the far-field doublet of any 2-D body is
``mu = U (m_a / rho + S) / (2 pi)`` with S its section area and m_a its added mass
along the stream. For a circle both terms are ``pi a^2``; for a square of side s the
tabulated added mass (about 1.51 rho pi (s/2)^2) gives ``a`` within about 5% of
the equal-area value ``s / sqrt(pi)``, while the half-width ``a = w/2`` would be 12% low.
The equal-area circle is the usual solid-blockage choice and needs no table.
Forces per unit span are multiplied by H.

The image series in closed form
-------------------------------
Reflecting a doublet whose axis is parallel to the walls across a wall gives a doublet
of the same strength and orientation. Reflections across ``y = h/2`` (``y -> h - y``)
and ``y = -h/2`` (``y -> -h - y``), applied alternately, give all images:

* order j odd:  ``y = j h - c`` (behind the positive wall), ``y = -j h - c`` (negative);
* order j even: ``y = c + j h`` (positive), ``y = c - j h`` (negative).

That is the set ``{c + 2 n h} U {(2n + 1) h - c}``, n over all integers. With
``sum_n 1/(zeta - 2 i h n) = alpha coth(alpha zeta)``, ``alpha = pi / (2 h)``, the
complex potential of the doublet and all its images is

    w(z) = U z + mu alpha [coth(alpha (z - i c)) + tanh(alpha (z + i c))],

and ``Im(dw/dz) = 0`` on both walls. Removing the body's own term ``mu / (z - i c)``
leaves the image flow ``W_img(z)`` (complex velocity ``u - i v``). At the body:

* the periodic images ``c + 2 n h`` add ``mu alpha^2 / 3`` to u and no gradient;
* the reflected images add ``mu alpha^2 sec^2(pi c / h)`` to u and the gradient
  ``dW/dz = -2 i mu alpha^3 sec^2(pi c / h) tan(pi c / h)``.

Blasius' theorem, ``F_x - i F_y = (i rho / 2) oint (dw/dz)^2 dz``, around the doublet
alone leaves only the cross term with the external flow (Lagally's theorem):

    F_x - i F_y = 2 pi rho mu dW_ext/dz (z = i c),

so with ``x = pi c / h`` the lateral force per unit span, times H, is

    F = H pi^4 rho mu^2 / (2 h^3) tan(x) sec^2(x),
    dF/dy = H pi^5 rho mu^2 / (2 h^4) sec^2(x) (3 sec^2(x) - 2),

zero at the centre, odd in c, toward the nearer wall, and with the solid-blockage
velocity ratio

    epsilon = (u_img / U) = (pi^2 a^2 / (4 h^2)) (1/3 + sec^2(x)),

which at the centre is Allen and Vincenti's ``(pi^2 / 3) (a / h)^2``. The walls'
potential is ``V(c) = -int_0^c F dc = -H pi^3 rho mu^2 tan^2(x) / (4 h^2)``.

One image at signed distance ``s = y_img - c`` pulls the body toward itself with
``4 pi rho mu^2 H / s^3`` and adds ``U a^2 / s^2`` to the velocity at the body; this is
how ``images-N`` sums term by term. Splitting the infinite sum by wall (images at
``y > h/2`` and at ``y < -h/2``), with the Hurwitz zeta function
``zeta(3, q) = sum_{n>=0} (n + q)^-3 = -psi''(q) / 2``,

    F_+ =  H pi rho mu^2 / (2 h^3) [zeta(3) + zeta(3, 1/2 - c/h)],
    F_- = -H pi rho mu^2 / (2 h^3) [zeta(3) + zeta(3, 1/2 + c/h)],

(``zeta(3)`` from the periodic images ``c +- 2 n h``, the Hurwitz terms from the
reflected ones), and ``F_+ + F_-`` equals the tan/sec form by the reflection formula
``psi''(1 - q) - psi''(q) = 2 pi^3 cot(pi q) csc^2(pi q)``.

The force is that on the doublet, quasi-steady (the swing speed is small beside U).
For a finite body the doublet's own reflection in the body is of higher order,
``O((a / h)^4)`` relative.

The paper's model
-----------------
A doublet ``k = U a^2`` at the body and one mirror doublet behind each wall, at
``h - c`` and ``-h - c``. Each doublet adds ``k / r^2`` to the streamwise velocity at a
point on its lateral axis (the paper's eqs. 4 and 5 at 90 degrees: ``V_theta``'s
magnitude ``U + k / r^2`` from the body's doublet, ``k / r^2`` from each image). At the
two faces that look at the walls, ``y = c +- w/2``, that makes the paper's six
velocities (three doublets, two faces); the body's own doublet is taken at the faces,
``r = w/2``, and each image at its distance to each face. With ``q = rho V^2 / 2`` at each face and
Bernoulli's ``p = p_0 - q``, the lateral force on the face area ``A_ref = L H`` is

    F = A_ref (q_+ - q_-).

Its wall parts use ``V_+^2 - V_-^2 = (V_+ + V_-)(V_+ - V_-)``, in which the body's own
doublet cancels from ``V_+ - V_-`` and each image adds its own difference, so
``F_+ + F_- = F`` exactly. The model gives no blockage ratio (NaN).
"""
from __future__ import annotations

import abc
import math
import re
from dataclasses import dataclass
from typing import Any, Tuple

import numpy as np
import scipy.special

from slung_sim.errors import SlungSimError

#: Model codes, as in WallForce.msg.
MODEL_NONE: int = 0
MODEL_PAPER: int = 1
MODEL_IMAGES: int = 2
MODEL_IMAGES_TRUNCATED: int = 3

#: Largest N accepted in ``images-N``.
MAX_IMAGE_COUNT: int = 100_000

_ZETA_3: float = float(scipy.special.zeta(3.0))
_GAUSS_LEGENDRE = np.polynomial.legendre.leggauss(64)
_TRUNCATED_PATTERN = re.compile(r"^images-(\d+)$")


# -- force laws ------------------------------------------------------------------------
# Plain arithmetic on floats or on arrays of one shape: the models below call these, and
# the batch kernel (batch_kernel.py) compiles these very functions, so the physics is
# written once.
def paper_force_and_stiffness(offset_m, tunnel_width_m, half_box_width_m, strength_m3_s,
                              own_face_speed_m_s, half_rho_area_kg_m):
    """The paper model's lateral force F [N] and dF/dy [N/m] at body offset c [m].

    Parameters
    ----------
    offset_m : float or ndarray
        c, the body centre's lateral offset [m].
    tunnel_width_m : float or ndarray
        h [m].
    half_box_width_m : float or ndarray
        w/2 [m].
    strength_m3_s : float or ndarray
        k = U a^2 [m^3/s].
    own_face_speed_m_s : float or ndarray
        U + k / (w/2)^2, the body's own doublet at its faces [m/s].
    half_rho_area_kg_m : float or ndarray
        rho A_ref / 2 = rho L H / 2 [kg/m].

    Notes
    -----
    Distances: positive-wall image (at h - c) to the +face ``h - 2c - w/2`` and to the
    -face ``h - 2c + w/2``; negative-wall image (at -h - c) to the +face
    ``h + 2c + w/2`` and to the -face ``h + 2c - w/2``. Each adds ``k / d^2``; its
    derivative ``d(k/d^2)/dc = -2 k/d^3 dd/dc`` with ``dd/dc = -2`` (positive image)
    or ``+2`` (negative).
    """
    twice = 2.0 * offset_m
    toward_positive = tunnel_width_m - twice
    toward_negative = tunnel_width_m + twice
    inverse_pp = 1.0 / (toward_positive - half_box_width_m)
    inverse_pm = 1.0 / (toward_positive + half_box_width_m)
    inverse_np = 1.0 / (toward_negative + half_box_width_m)
    inverse_nm = 1.0 / (toward_negative - half_box_width_m)
    pp = strength_m3_s * inverse_pp * inverse_pp
    pm = strength_m3_s * inverse_pm * inverse_pm
    np_ = strength_m3_s * inverse_np * inverse_np
    nm = strength_m3_s * inverse_nm * inverse_nm
    v_plus = own_face_speed_m_s + pp + np_
    v_minus = own_face_speed_m_s + pm + nm
    force = half_rho_area_kg_m * (v_plus * v_plus - v_minus * v_minus)
    dv_plus = 4.0 * (pp * inverse_pp - np_ * inverse_np)
    dv_minus = 4.0 * (pm * inverse_pm - nm * inverse_nm)
    stiffness = 2.0 * half_rho_area_kg_m * (v_plus * dv_plus - v_minus * dv_minus)
    return force, stiffness


def image_series_force_and_stiffness(tangent, force_coefficient_n, stiffness_coefficient_n_per_m):
    """The infinite series' F [N] and dF/dy [N/m] from ``tangent = tan(pi c / h)``.

    ``F = C_F tan(x) sec^2(x)`` and ``dF/dy = C_S sec^2(x) (3 sec^2(x) - 2)`` with
    ``C_F = H pi^4 rho mu^2 / (2 h^3)`` [N] and ``C_S = H pi^5 rho mu^2 / (2 h^4)`` [N/m].
    The tangent is taken by the caller (math.tan for a float, numpy for arrays).
    """
    sec_sq = 1.0 + tangent * tangent
    force = force_coefficient_n * tangent * sec_sq
    stiffness = stiffness_coefficient_n_per_m * sec_sq * (3.0 * sec_sq - 2.0)
    return force, stiffness


def truncated_images_force_and_stiffness(offset_m, tunnel_width_m, pair_constant_n_m3,
                                         image_count):
    """The first ``image_count`` images summed term by term: F [N] and dF/dy [N/m].

    ``pair_constant_n_m3 = 4 pi rho mu^2 H``: one image at signed distance s pulls with
    ``C / s^3``. The reflected images (odd orders) sit at ``+-j h - c``, so
    ``s = +-j h - 2c`` and ``d(C/s^3)/dc = 6 C / s^4``; the even orders sit at
    ``c -+ j h``, equal and opposite, with no net force or stiffness.
    """
    force = 0.0 * offset_m
    stiffness = 0.0 * offset_m
    # The smallest terms (outermost orders) first, to keep the sum accurate.
    for order in range(image_count // 2, 0, -1):
        if order % 2:
            for distance in (-order * tunnel_width_m - 2.0 * offset_m,
                             order * tunnel_width_m - 2.0 * offset_m):
                force = force + pair_constant_n_m3 / distance ** 3
                stiffness = stiffness + 6.0 * pair_constant_n_m3 / distance ** 4
    return force, stiffness


#: Columns of :meth:`WallModel.kernel_coefficients`.
KERNEL_COEFFICIENT_COUNT: int = 5


def _coefficient_rows(*columns) -> np.ndarray:
    """Stack per-configuration constants (floats or arrays) into kernel rows."""
    arrays = np.broadcast_arrays(*[np.atleast_1d(np.asarray(c, dtype=float)) for c in columns])
    rows = np.zeros((arrays[0].size, KERNEL_COEFFICIENT_COUNT))
    for index, column in enumerate(arrays):
        rows[:, index] = column.ravel()
    return rows


def parse_wall_model_name(name: Any) -> Tuple[int, int]:
    """Check a wall-model name and return ``(model_code, image_count)``.

    Parameters
    ----------
    name : str
        ``"none"``, ``"paper"``, ``"images"`` or ``"images-N"`` with N a positive even
        integer up to :data:`MAX_IMAGE_COUNT`.

    Returns
    -------
    tuple of int
        The WallForce.msg model code and the number of images (0 for the closed form
        and for ``none``; 2 for ``paper``).

    Raises
    ------
    SlungSimError
        For anything else, naming the value.
    """
    if not isinstance(name, str):
        raise SlungSimError(f"wall_model={name!r} must be a string: none|paper|images|images-N")
    if name == "none":
        return MODEL_NONE, 0
    if name == "paper":
        return MODEL_PAPER, 2
    if name == "images":
        return MODEL_IMAGES, 0
    match = _TRUNCATED_PATTERN.match(name)
    if match:
        count = int(match.group(1))
        if count < 2 or count % 2 or count > MAX_IMAGE_COUNT:
            raise SlungSimError(
                f"wall_model={name!r}: N must be an even number of images from 2 to "
                f"{MAX_IMAGE_COUNT}, so that both walls get the same images")
        return MODEL_IMAGES_TRUNCATED, count
    raise SlungSimError(f"wall_model={name!r} is not one of none|paper|images|images-N")


@dataclass(frozen=True)
class WallForceResult:
    """What the walls do to the load at one swing angle; mirrors WallForce.msg.

    Attributes
    ----------
    lateral_force_n : float
        Lateral force on the load along +y [N].
    pivot_moment_n_m : float
        ``l cos(theta) F``, about +x, positive drives theta up [N m].
    positive_wall_force_n, negative_wall_force_n : float
        Parts of the force due to the images behind the +h/2 and -h/2 walls [N];
        they sum to ``lateral_force_n``.
    image_positions_m : ndarray, shape (n_images,)
        Lateral positions of the images used [m]; for the closed form, the nearest
        image behind each wall, negative-wall image first.
    blockage_velocity_ratio : float
        Solid-blockage ratio (U_local - U) / U at the body [-]; NaN if undefined.
    stiffness_n_per_m : float
        dF/dy [N/m]; positive near the centre (the walls are a negative spring).
    model_code : int
        WallForce.msg MODEL_* constant.
    model_name : str
        The name the model was made from.
    image_count : int
        Number of images summed; 0 for the closed form [-].
    lateral_offset_m : float
        The body-centre offset y the force was computed at [m].
    """

    lateral_force_n: float
    pivot_moment_n_m: float
    positive_wall_force_n: float
    negative_wall_force_n: float
    image_positions_m: np.ndarray
    blockage_velocity_ratio: float
    stiffness_n_per_m: float
    model_code: int
    model_name: str
    image_count: int
    lateral_offset_m: float = 0.0


def default_equivalent_radius_m(box_length_m, box_width_m):
    """Radius of the circle with the planform section's area, ``sqrt(L w / pi)`` [m]."""
    return np.sqrt(np.asarray(box_length_m, dtype=float) * box_width_m / np.pi)


@dataclass(frozen=True)
class WallGeometry:
    """Inputs every wall model needs; floats, or arrays of one shape for a batch.

    Attributes
    ----------
    tunnel_width_m : float or ndarray
        h, wall to wall [m].
    box_length_m, box_width_m, box_height_m : float or ndarray
        L (along x), w (along y), H [m].
    equivalent_radius_m : float or ndarray
        a, the doublet's equivalent radius [m].
    freestream_speed_m_s : float or ndarray
        U [m/s].
    air_density_kg_m3 : float or ndarray
        rho [kg/m^3].
    centre_distance_m : float or ndarray
        l, pivot to box centre [m].
    """

    tunnel_width_m: Any
    box_length_m: Any
    box_width_m: Any
    box_height_m: Any
    equivalent_radius_m: Any
    freestream_speed_m_s: Any
    air_density_kg_m3: Any
    centre_distance_m: Any

    @classmethod
    def from_config(cls, config: Any) -> "WallGeometry":
        """Take the geometry from an ExperimentConfig (or anything with its attributes)."""
        return cls(
            tunnel_width_m=float(config.tunnel_width_m),
            box_length_m=float(config.box_length_m),
            box_width_m=float(config.box_width_m),
            box_height_m=float(config.box_height_m),
            equivalent_radius_m=float(config.resolved_equivalent_radius_m),
            freestream_speed_m_s=float(config.freestream_speed_m_s),
            air_density_kg_m3=float(config.air_density_kg_m3),
            centre_distance_m=float(config.centre_distance_m),
        )

    @classmethod
    def stack(cls, configs) -> "WallGeometry":
        """One geometry whose fields are arrays of shape (n_configs,), for a batch."""
        singles = [cls.from_config(config) for config in configs]
        return cls(**{name: np.array([getattr(single, name) for single in singles])
                      for name in cls.__dataclass_fields__})

    @property
    def doublet_strength_m3_s(self):
        """mu = U a^2 per unit span [m^3/s]."""
        return self.freestream_speed_m_s * self.equivalent_radius_m ** 2


class WallModel(abc.ABC):
    """Base of the wall models; see the module docstring for the physics.

    Parameters
    ----------
    geometry : WallGeometry
        Floats for :meth:`evaluate`; arrays of one shape also work with
        :meth:`force_and_stiffness` and :meth:`evaluate_many` (the batch stepper).
    name : str
        The model's name (as parsed by :func:`parse_wall_model_name`).
    """

    code: int = MODEL_NONE

    def __init__(self, geometry: WallGeometry, name: str) -> None:
        self.geometry = geometry
        self.name = name
        self.image_count = parse_wall_model_name(name)[1]

    # -- vectorized core -------------------------------------------------------------
    @abc.abstractmethod
    def force_and_stiffness(self, lateral_offset_m):
        """Lateral force F [N] and dF/dy [N/m] at body offset(s) y; broadcasts."""

    def kernel_coefficients(self) -> np.ndarray:
        """The force law's constants, one row per configuration, for batch_kernel.

        Returns
        -------
        ndarray, shape (n_configs, KERNEL_COEFFICIENT_COUNT)
            The law's arguments after the offset, in order, zero-padded.
        """
        return _coefficient_rows(self.geometry.tunnel_width_m)

    @abc.abstractmethod
    def _details(self, lateral_offset_m: float):
        """(positive part, negative part, image positions, blockage) at one offset."""

    def evaluate_many(self, swing_angle_rad):
        """Vectorized ``(lateral_force_n, stiffness_n_per_m)`` at swing angles [rad]."""
        return self.force_and_stiffness(self.geometry.centre_distance_m * np.sin(swing_angle_rad))

    # -- scalar, message-shaped ------------------------------------------------------
    def evaluate(self, swing_angle_rad: float) -> WallForceResult:
        """Everything WallForce.msg carries, at one swing angle.

        Parameters
        ----------
        swing_angle_rad : float
            theta [rad]; the body centre is at ``y = l sin(theta)``.

        Raises
        ------
        SlungSimError
            If the angle is not finite or puts the body centre outside the tunnel.
        """
        angle = float(swing_angle_rad)
        if not math.isfinite(angle):
            raise SlungSimError(f"swing_angle_rad={swing_angle_rad!r} is not finite")
        length = float(self.geometry.centre_distance_m)
        offset = length * math.sin(angle)
        half_width = 0.5 * float(self.geometry.tunnel_width_m)
        if abs(offset) >= half_width:
            raise SlungSimError(
                f"swing_angle_rad={angle!r} puts the load centre at y={offset!r} m, outside "
                f"the tunnel walls at +-{half_width!r} m")
        force, stiffness = self.force_and_stiffness(offset)
        force = float(force)
        positive, negative, positions, blockage = self._details(offset)
        return WallForceResult(
            lateral_force_n=force,
            pivot_moment_n_m=length * math.cos(angle) * force,
            positive_wall_force_n=float(positive),
            negative_wall_force_n=float(negative),
            image_positions_m=np.asarray(positions, dtype=float),
            blockage_velocity_ratio=float(blockage),
            stiffness_n_per_m=float(stiffness),
            model_code=self.code,
            model_name=self.name,
            image_count=self.image_count,
            lateral_offset_m=offset,
        )

    def potential_energy_j(self, lateral_offset_m):
        """The walls' potential ``V(y) = -int_0^y F dy`` [J]; broadcasts over y.

        By 64-point Gauss-Legendre quadrature here: F is analytic on [0, y] for any body
        that does not touch a wall, so the rule is accurate to rounding.
        """
        y = np.asarray(lateral_offset_m, dtype=float)
        nodes, weights = _GAUSS_LEGENDRE
        points = 0.5 * y[..., None] * (nodes + 1.0)
        force, _ = self.force_and_stiffness(points)
        value = -0.5 * y * np.sum(weights * force, axis=-1)
        return float(value) if value.ndim == 0 else value

    def _nearest_images(self, offset: float) -> np.ndarray:
        width = float(self.geometry.tunnel_width_m)
        return np.array([-width - offset, width - offset])


class NoWalls(WallModel):
    """``none``: no walls, no force, no blockage."""

    code = MODEL_NONE

    def force_and_stiffness(self, lateral_offset_m):
        zero = np.zeros_like(np.asarray(lateral_offset_m, dtype=float))
        return (zero, zero) if zero.ndim else (0.0, 0.0)

    def _details(self, lateral_offset_m):
        return 0.0, 0.0, np.empty(0), 0.0

    def potential_energy_j(self, lateral_offset_m):
        zero = np.zeros_like(np.asarray(lateral_offset_m, dtype=float))
        return zero if zero.ndim else 0.0


class PaperWalls(WallModel):
    """``paper``: face dynamic pressures from a doublet and two mirror doublets."""

    code = MODEL_PAPER

    def __init__(self, geometry: WallGeometry, name: str) -> None:
        super().__init__(geometry, name)
        # Constants of the formulas, computed once (arrays of them for a batch).
        self._k = geometry.doublet_strength_m3_s
        self._half_box = 0.5 * geometry.box_width_m
        self._own = geometry.freestream_speed_m_s + self._k / (self._half_box * self._half_box)
        self._half_rho_area = 0.5 * geometry.air_density_kg_m3 * geometry.box_length_m \
            * geometry.box_height_m

    def _face_terms(self, c):
        """k/d^2 from each image at each face (see :func:`paper_force_and_stiffness`)."""
        k, half_box = self._k, self._half_box
        toward_positive = self.geometry.tunnel_width_m - 2.0 * c
        toward_negative = self.geometry.tunnel_width_m + 2.0 * c
        return [k / distance ** 2 for distance in (
            toward_positive - half_box, toward_positive + half_box,
            toward_negative + half_box, toward_negative - half_box)]

    def force_and_stiffness(self, lateral_offset_m):
        return paper_force_and_stiffness(lateral_offset_m, self.geometry.tunnel_width_m,
                                         self._half_box, self._k, self._own,
                                         self._half_rho_area)

    def kernel_coefficients(self) -> np.ndarray:
        return _coefficient_rows(self.geometry.tunnel_width_m, self._half_box, self._k,
                                 self._own, self._half_rho_area)

    def _details(self, lateral_offset_m):
        pp, pm, np_, nm = self._face_terms(lateral_offset_m)
        v_sum = 2.0 * self._own + pp + np_ + pm + nm
        positive = self._half_rho_area * v_sum * (pp - pm)
        negative = self._half_rho_area * v_sum * (np_ - nm)
        return positive, negative, self._nearest_images(lateral_offset_m), math.nan


class ImageSeriesWalls(WallModel):
    """``images``: the infinite image series in closed form, Lagally force."""

    code = MODEL_IMAGES

    def __init__(self, geometry: WallGeometry, name: str) -> None:
        super().__init__(geometry, name)
        h = geometry.tunnel_width_m
        # H pi rho mu^2, and the force and stiffness coefficients, computed once.
        self._span_scale = geometry.box_height_m * math.pi * geometry.air_density_kg_m3 \
            * geometry.doublet_strength_m3_s ** 2
        self._pi_over_h = math.pi / h
        self._force_coefficient = self._span_scale * math.pi ** 3 / (2.0 * h ** 3)
        self._stiffness_coefficient = self._span_scale * math.pi ** 4 / (2.0 * h ** 4)
        self._scalar = isinstance(h, float)

    def _scale(self):
        return self._span_scale, self.geometry.tunnel_width_m

    def force_and_stiffness(self, lateral_offset_m):
        # math for one float (the stepper's hot loop), numpy for arrays (the batch).
        xp = math if self._scalar and isinstance(lateral_offset_m, float) else np
        return image_series_force_and_stiffness(xp.tan(self._pi_over_h * lateral_offset_m),
                                                self._force_coefficient,
                                                self._stiffness_coefficient)

    def kernel_coefficients(self) -> np.ndarray:
        return _coefficient_rows(self._pi_over_h, self._force_coefficient,
                                 self._stiffness_coefficient)

    def blockage_velocity_ratio(self, lateral_offset_m):
        """(pi^2 a^2 / (4 h^2)) (1/3 + sec^2(pi c / h)) [-]; broadcasts."""
        g = self.geometry
        h = g.tunnel_width_m
        xp = math if isinstance(lateral_offset_m, float) and isinstance(h, float) else np
        x = math.pi * lateral_offset_m / h
        return (math.pi ** 2 * g.equivalent_radius_m ** 2 / (4.0 * h ** 2)) \
            * (1.0 / 3.0 + 1.0 / xp.cos(x) ** 2)

    def wall_parts(self, lateral_offset_m):
        """(F_+, F_-) [N], the series split by wall (Hurwitz zeta); broadcasts."""
        span_scale, h = self._scale()
        coefficient = span_scale / (2.0 * h ** 3)
        ratio = lateral_offset_m / h
        # -psi''(q) / 2 = sum_{n>=0} (n + q)^-3 is the Hurwitz zeta function zeta(3, q).
        positive = coefficient * (_ZETA_3 + scipy.special.zeta(3.0, 0.5 - ratio))
        negative = -coefficient * (_ZETA_3 + scipy.special.zeta(3.0, 0.5 + ratio))
        return positive, negative

    def _details(self, lateral_offset_m):
        positive, negative = self.wall_parts(lateral_offset_m)
        return (positive, negative, self._nearest_images(lateral_offset_m),
                self.blockage_velocity_ratio(lateral_offset_m))

    def potential_energy_j(self, lateral_offset_m):
        span_scale, h = self._scale()
        value = -span_scale * math.pi ** 2 * np.tan(math.pi * np.asarray(lateral_offset_m) / h) \
            ** 2 / (4.0 * h ** 2)
        return float(value) if np.ndim(value) == 0 else value


def image_positions_m(lateral_offset_m, tunnel_width_m, image_count: int) -> np.ndarray:
    """The first ``image_count`` images of a doublet at c between walls at +-h/2.

    Order j = 1 .. image_count/2, negative-wall image first within each order:
    odd j: ``-j h - c``, ``j h - c``; even j: ``c - j h``, ``c + j h``.

    Returns
    -------
    ndarray, shape (image_count,) + shape of c
        Image y positions [m].
    """
    c = np.asarray(lateral_offset_m, dtype=float)
    h = np.asarray(tunnel_width_m, dtype=float)
    rows = []
    for order in range(1, image_count // 2 + 1):
        if order % 2:
            rows += [-order * h - c, order * h - c]
        else:
            rows += [c - order * h, c + order * h]
    return np.array(np.broadcast_arrays(*rows))


class TruncatedImageWalls(WallModel):
    """``images-N``: the first N images summed term by term."""

    code = MODEL_IMAGES_TRUNCATED

    def _pair_constant(self):
        g = self.geometry
        return 4.0 * math.pi * g.air_density_kg_m3 * g.doublet_strength_m3_s ** 2 * g.box_height_m

    def force_and_stiffness(self, lateral_offset_m):
        return truncated_images_force_and_stiffness(
            lateral_offset_m, self.geometry.tunnel_width_m, self._pair_constant(),
            self.image_count)

    def kernel_coefficients(self) -> np.ndarray:
        return _coefficient_rows(self.geometry.tunnel_width_m, self._pair_constant())

    def _details(self, lateral_offset_m):
        c = float(lateral_offset_m)
        positions = image_positions_m(c, self.geometry.tunnel_width_m, self.image_count)
        distances = positions - c
        terms = self._pair_constant() / distances ** 3
        positive = float(np.sum(terms[distances > 0.0]))
        negative = float(np.sum(terms[distances < 0.0]))
        blockage = float(np.sum(self.geometry.equivalent_radius_m ** 2 / distances ** 2))
        return positive, negative, positions, blockage


_MODEL_CLASSES = {
    MODEL_NONE: NoWalls,
    MODEL_PAPER: PaperWalls,
    MODEL_IMAGES: ImageSeriesWalls,
    MODEL_IMAGES_TRUNCATED: TruncatedImageWalls,
}


def make_wall_model(name: str, config: Any) -> WallModel:
    """Make the wall model called ``name`` for one configuration.

    Parameters
    ----------
    name : str
        ``none``, ``paper``, ``images`` or ``images-N``.
    config : ExperimentConfig or WallGeometry
        Where the tunnel, box and flow come from.

    Returns
    -------
    WallModel
        Call ``evaluate(swing_angle_rad)`` for a :class:`WallForceResult`.
    """
    code, _ = parse_wall_model_name(name)
    geometry = config if isinstance(config, WallGeometry) else WallGeometry.from_config(config)
    return _MODEL_CLASSES[code](geometry, name)


def make_batch_wall_model(name: str, configs) -> WallModel:
    """The wall model ``name`` over many configurations at once (array geometry)."""
    code, _ = parse_wall_model_name(name)
    return _MODEL_CLASSES[code](WallGeometry.stack(configs), name)
