"""The section's loads tabulated over offset and yaw from one potential, for the runs.

The boundary-integral loads derive from ``V(c, psi) = -pi rho U^2 H G(c, psi)`` with
``G = mu_x / U`` [m^2] a property of the section and the tunnel alone (checked in the
tests to the solver's accuracy). :class:`SectionTable` holds G (and the blockage ratio)
as a tensor Chebyshev series in ``x = (2/pi) asin(c / C(psi))``, ``C`` = the contact
offset (which unfolds the square-root behaviour at contact), even in x, and in psi on
[0, pi/2] (V is even and pi-periodic in psi). The force, moment and stiffness are the
series' exact derivatives, so a run is conservative. Between the last tabulated gap and
contact, G continues as its quadratic Taylor polynomial in x. The table is built once per
geometry and kept in the user's cache (``$XDG_CACHE_HOME/slung-lab``, else
``~/.cache/slung-lab``), keyed by the geometry and :data:`SOLVER_VERSION`.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.walls.section.contour import Section, SectionShape, discretize
from slung_sim.physics.walls.section.solver import SectionSolver, State

#: Bumped whenever the solver or the table's layout changes: it is part of the cache key.
SOLVER_VERSION: int = 2
#: How far from psi = 0 and pi/2 the fold correction of evaluate_table reaches [rad].
FOLD_WIDTH_RAD: float = math.pi / 8.0
#: |c| / C(0) from which the locked law continues linearly (see locked_force_and_stiffness).
CONTACT_RATIO_LIMIT: float = 1.0 - 1e-6
#: Fewest and most contour nodes of a table solve (more as the gap to a wall closes).
MIN_NODES: int = 400
MAX_NODES: int = 1600


@dataclass(frozen=True)
class TableSpec:
    """What a table is built for; its JSON is the cache key.

    Attributes
    ----------
    shape : str
        ``rectangle`` or ``ellipse``.
    length_m, width_m, corner_radius_m : float
        The section [m].
    tunnel_width_m : float
        h [m].
    offset_terms : int
        Even Chebyshev terms in x (2 * offset_terms - 1 is the degree).
    yaw_terms : int
        Chebyshev terms in psi on [0, pi/2].
    locked_terms : int
        Even Chebyshev terms in x of the separate yaw-0 series (the locked-yaw model).
    minimum_gap_m : float
        The smallest gap to a wall solved (at psi = 0); closer, G's Taylor polynomial.
    solver_version : int
        :data:`SOLVER_VERSION` at build time.
    """

    shape: str
    length_m: float
    width_m: float
    corner_radius_m: float
    tunnel_width_m: float
    offset_terms: int = 18
    yaw_terms: int = 16
    locked_terms: int = 48
    minimum_gap_m: float = 0.0
    solver_version: int = SOLVER_VERSION

    @property
    def section(self) -> Section:
        """The :class:`Section` it describes."""
        return Section(SectionShape(self.shape), self.length_m, self.width_m,
                       self.corner_radius_m)

    @property
    def resolved_minimum_gap_m(self) -> float:
        """minimum_gap_m, or 2 % of the width when 0 [m]."""
        return self.minimum_gap_m or 0.02 * self.width_m

    def key(self) -> str:
        """A hash of the spec, the cache file's name."""
        text = json.dumps(asdict(self), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:24]


def cache_directory() -> Path:
    """``$XDG_CACHE_HOME/slung-lab/walls_section`` or ``~/.cache/slung-lab/walls_section``."""
    root = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(root) / "slung-lab" / "walls_section"


def _chebyshev_points(count: int) -> FloatArray:
    """cos(pi (k + 1/2) / count), k = 0..count-1: descending from near 1 to near -1."""
    return np.cos(math.pi * (np.arange(count) + 0.5) / count)


class TableLoads(NamedTuple):
    """The table's answer at one state, per unit stream pressure and span (see
    :meth:`SectionTable.loads` for the scaling)."""

    #: G = mu_x / U [m^2].
    dipole_per_stream_m2: float
    #: dG/dc [m].
    slope_offset_m: float
    #: dG/dpsi at fixed c [m^2/rad].
    slope_yaw_m2: float
    #: d^2G/dc^2 [-].
    curvature_offset: float
    #: (u_local - U) / U [-].
    blockage_velocity_ratio: float


@numba.njit(cache=True, error_model="numpy")
def _chebyshev_rows(xi: complex, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """T_n(xi), T_n'(xi), T_n''(xi) for n < count (float or complex xi, arrays of its type)."""
    t = np.zeros(count) * xi
    dt = np.zeros(count) * xi
    ddt = np.zeros(count) * xi
    t[0] = 1.0
    if count > 1:
        t[1] = xi
        dt[1] = 1.0
    for n in range(1, count - 1):
        t[n + 1] = 2.0 * xi * t[n] - t[n - 1]
        dt[n + 1] = 2.0 * t[n] + 2.0 * xi * dt[n] - dt[n - 1]
        ddt[n + 1] = 4.0 * dt[n] + 2.0 * xi * ddt[n] - ddt[n - 1]
    return t, dt, ddt


@numba.njit(cache=True, error_model="numpy")
def _raw(coefficients: FloatArray, blockage: FloatArray, x_max: float, geometry: FloatArray,
         offset: complex, psi: complex) -> tuple[complex, complex, complex, complex, complex,
                                                 complex]:
    """The series at (c, psi in [0, pi/2]): G, dG/dc, dG/dpsi|c, d2G/dc2, d2G/dc dpsi,
    blockage; NaN at or beyond contact."""
    half_h, a, b, r, ellipse = geometry[0], geometry[1], geometry[2], geometry[3], geometry[4]
    s, co = np.sin(psi), np.cos(psi)
    if ellipse > 0.5:
        extent = np.sqrt(a * a * s * s + b * b * co * co)
        extent_slope = (a * a - b * b) * s * co / extent
    else:
        extent = (a - r) * s + (b - r) * co + r
        extent_slope = (a - r) * co - (b - r) * s
    contact = half_h - extent
    ratio = offset / contact
    if not abs(ratio.real) < 1.0:
        nan = math.nan * (1.0 + 0.0 * offset)
        return nan, nan, nan, nan, nan, nan
    root = np.sqrt(1.0 - ratio * ratio)
    x = (2.0 / math.pi) * np.arcsin(ratio)
    x_c = (2.0 / math.pi) / (contact * root)
    x_cc = (2.0 / math.pi) * ratio / (contact * contact * root ** 3)
    x_p = (2.0 / math.pi) * ratio * extent_slope / (contact * root)
    x_pc = (2.0 / math.pi) * extent_slope / (contact * contact * root ** 3)
    inside = abs(x.real) <= x_max
    x_eval = x if inside else math.copysign(x_max, x.real) + 0.0 * x
    n_off, n_yaw = coefficients.shape
    # The yaw rows T_j(eta), T_j'(eta) once (one array); the offset rows by their
    # recurrence as the sum goes: T_2k(xi) = T_k(u), u = 2 xi^2 - 1 (the series is even).
    eta = 4.0 * psi / math.pi - 1.0
    rows = np.empty((2, n_yaw)) * (0.0 * eta)
    rows[0, 0] = 1.0
    rows[1, 0] = 0.0
    if n_yaw > 1:
        rows[0, 1] = eta
        rows[1, 1] = 1.0
    for j in range(1, n_yaw - 1):
        rows[0, j + 1] = 2.0 * eta * rows[0, j] - rows[0, j - 1]
        rows[1, j + 1] = 2.0 * rows[0, j] + 2.0 * eta * rows[1, j] - rows[1, j - 1]
    xi = x_eval / x_max
    u = 2.0 * xi * xi - 1.0
    zero = 0.0 * (x + psi)
    g = g_x = g_xx = g_p = g_xp = g_xxp = bl = zero
    scale_x = 1.0 / x_max
    scale_p = 4.0 / math.pi
    # T_k(u), dT_k/du, d2T_k/du2 for k and k - 1.
    t, t_prev = 1.0 + zero, zero
    dt, dt_prev = zero, zero
    ddt, ddt_prev = zero, zero
    for k in range(n_off):
        if k == 1:
            t, t_prev, dt, dt_prev, ddt, ddt_prev = u, t, 1.0 + zero, dt, zero, ddt
        elif k > 1:
            t, t_prev, dt, dt_prev, ddt, ddt_prev = (
                2.0 * u * t - t_prev, t, 2.0 * t + 2.0 * u * dt - dt_prev, dt,
                4.0 * dt + 2.0 * u * ddt - ddt_prev, ddt)
        row_t = t
        row_d = 4.0 * xi * dt * scale_x
        row_dd = (16.0 * xi * xi * ddt + 4.0 * dt) * scale_x * scale_x
        v = vp = w = zero
        for j in range(n_yaw):
            cj = coefficients[k, j]
            v += cj * rows[0, j]
            vp += cj * rows[1, j]
            w += blockage[k, j] * rows[0, j]
        vp *= scale_p
        g += row_t * v
        g_x += row_d * v
        g_xx += row_dd * v
        g_p += row_t * vp
        g_xp += row_d * vp
        g_xxp += row_dd * vp
        bl += row_t * w
    if not inside:  # G's quadratic Taylor polynomial in x beyond the last tabulated gap
        d = x - x_eval
        g = g + g_x * d + 0.5 * g_xx * d * d
        g_p = g_p + g_xp * d + 0.5 * g_xxp * d * d
        g_xp = g_xp + g_xxp * d
        g_x = g_x + g_xx * d
    slope_c = g_x * x_c
    curvature = g_xx * x_c * x_c + g_x * x_cc
    slope_p = g_p + g_x * x_p
    cross = g_xp * x_c + g_xx * x_c * x_p + g_x * x_pc
    return g, slope_c, slope_p, curvature, cross, bl


@numba.njit(cache=True, error_model="numpy")
def evaluate_table(coefficients: FloatArray, blockage: FloatArray, x_max: float,
                   geometry: FloatArray, offset_m: complex,
                   yaw_rad: complex) -> tuple[complex, complex, complex, complex, complex]:
    """``(G, dG/dc, dG/dpsi, d2G/dc2, blockage)`` at (c, psi), compiled.

    Complex c and psi give complex-step derivatives (the branches follow the real
    parts). ``geometry = (h/2, a, b, r, is_ellipse)``; ``coefficients[k, j]`` multiplies
    ``T_2k(x / x_max) T_j(4 psi / pi - 1)``. psi is folded into [0, pi/2] (V is even and
    pi-periodic); the series' small slopes in psi at the folds, e_0(c) and e_1(c), are
    taken out with weights of slope 1 at their fold that vanish :data:`FOLD_WIDTH_RAD`
    away (there the contact offset grows away from the fold), so that V is smooth across
    them (d2G/dc2 leaves out that correction's own c-curvature, exact at psi = 0). NaN
    at or beyond contact.
    """
    yaw = yaw_rad
    offset = offset_m + 0.0 * yaw_rad
    turns = math.floor(yaw.real / math.pi)
    psi = yaw - turns * math.pi + 0.0 * offset
    sign_psi = 1.0
    if psi.real > 0.5 * math.pi:
        psi = math.pi - psi
        sign_psi = -1.0
    g, g_c, g_p, g_cc, _, bl = _raw(coefficients, blockage, x_max, geometry, offset, psi)
    # Weights with slope 1 at their fold, vanishing with their slope FOLD_WIDTH_RAD away;
    # the folds' slopes are wanted only where a weight is not zero.
    width = FOLD_WIDTH_RAD
    if psi.real < width:
        _, _, e0, _, e0_c, _ = _raw(coefficients, blockage, x_max, geometry, offset,
                                    0.0 * psi)
        if math.isfinite(e0.real):  # else the fold lies beyond contact: unreachable here
            q0 = psi * (1.0 - psi / width) ** 2
            g = g - e0 * q0
            g_c = g_c - e0_c * q0
            g_p = g_p - e0 * (1.0 - psi / width) * (1.0 - 3.0 * psi / width)
    far = 0.5 * math.pi - psi
    if far.real < width:
        _, _, e1, _, e1_c, _ = _raw(coefficients, blockage, x_max, geometry, offset,
                                    0.0 * psi + 0.5 * math.pi)
        if math.isfinite(e1.real):
            q1 = -far * (1.0 - far / width) ** 2
            g = g - e1 * q1
            g_c = g_c - e1_c * q1
            g_p = g_p - e1 * (1.0 - far / width) * (1.0 - 3.0 * far / width)
    return g, g_c, sign_psi * g_p, g_cc, bl


# The locked law in three parts, so that the batch kernel (batch/pendulum_kernel.py) can
# run the middle one, the series, across a chunk of configurations at once (the loop
# that vectorizes) with the very operations of the scalar law: the kernel and the
# stepper agree bit for bit. The series T_2k(xi) = T_k(u), u = 2 xi^2 - 1, is summed by
# Clenshaw's recurrence with its first two u-derivatives: half the degree of the sum in
# xi, no T_n tables, and no branch per term.
# fdlibm's (e_asin.c) rational approximation of (asin(r) - r) / r on r^2 <= 1/4.
_ASIN_P = (1.66666666666666657415e-01, -3.25565818622400915405e-01,
           2.01212532134862925881e-01, -4.00555345006794114027e-02,
           7.91534994289814532176e-04, 3.47933107596021167570e-05)
_ASIN_Q = (-2.40339491173441421878e+00, 2.02094576023350569471e+00,
           -6.88283971605453293030e-01, 7.70381505559019352791e-02)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _asin_rational(z: float) -> float:
    p0, p1, p2, p3, p4, p5 = _ASIN_P
    q1, q2, q3, q4 = _ASIN_Q
    p = z * (p0 + z * (p1 + z * (p2 + z * (p3 + z * (p4 + z * p5)))))
    q = 1.0 + z * (q1 + z * (q2 + z * (q3 + z * q4)))
    return p / q


@numba.njit(cache=True, error_model="numpy", inline="always")
def locked_asin(ratio: float) -> float:
    """asin on [-1, 1] within 2 ulp (fdlibm's approximation), without a branch or a
    call, so that a loop over it vectorizes: r + r R(r^2) below |r| = 1/2, and
    pi/2 - 2 asin(sqrt((1 - |r|) / 2)) above, both computed and one selected."""
    near_zero = ratio + ratio * _asin_rational(ratio * ratio)
    half_gap = 0.5 * (1.0 - abs(ratio))
    root = math.sqrt(half_gap)
    near_one = math.copysign(0.5 * math.pi - 2.0 * (root + root * _asin_rational(half_gap)),
                             ratio)
    return near_zero if abs(ratio) < 0.5 else near_one


@numba.njit(cache=True, error_model="numpy", inline="always")
def locked_map(offset_m: float, contact_m: float,
               x_max: float) -> tuple[float, float, float, float, float, float, bool]:
    """The locked law's map c -> u: ``(u, xi, x - x_eval, dx/dc, d2x/dc2, beyond, valid)``.

    ``x = (2/pi) asin(c / C)``, ``xi = x_eval / x_max`` with x_eval = x clipped to
    [-x_max, x_max] (beyond it G continues as its quadratic Taylor polynomial in x),
    ``u = 2 xi^2 - 1``; past :data:`CONTACT_RATIO_LIMIT` of contact the map is taken at
    the limit and ``beyond`` is the offset past it (an RK4 stage past contact: F
    continues linearly, so the step ends as a wall contact, not as a NaN); ``valid``
    is False for a non-finite c / C (the law is then NaN). Branch-free (selects), so
    that the batch kernel's loop over it vectorizes.
    """
    ratio = offset_m / contact_m
    valid = abs(ratio) < math.inf
    over = not abs(ratio) < CONTACT_RATIO_LIMIT
    limit = math.copysign(CONTACT_RATIO_LIMIT, ratio)
    beyond = offset_m - limit * contact_m if over & valid else 0.0
    ratio = (limit if valid else 0.0) if over else ratio
    root = math.sqrt(1.0 - ratio * ratio)
    x = (2.0 / math.pi) * locked_asin(ratio)
    x_c = (2.0 / math.pi) / (contact_m * root)
    x_cc = (2.0 / math.pi) * ratio / (contact_m * contact_m * (root * root * root))
    x_eval = x if abs(x) <= x_max else math.copysign(x_max, x)
    xi = x_eval / x_max
    return 2.0 * xi * xi - 1.0, xi, x - x_eval, x_c, x_cc, beyond, valid


@numba.njit(cache=True, error_model="numpy", inline="always")
def locked_clenshaw_step(a: float, two_u: float, b1: float, b2: float, d1: float, d2: float,
                         e1: float, e2: float) -> tuple[float, float, float]:
    """One step k of Clenshaw's recurrence and its u-derivatives:
    ``b_k = a_k + 2u b_k+1 - b_k+2``, ``b'_k = 2 b_k+1 + 2u b'_k+1 - b'_k+2``,
    ``b''_k = 4 b'_k+1 + 2u b''_k+1 - b''_k+2``."""
    return (a + two_u * b1 - b2, 2.0 * b1 + two_u * d1 - d2, 4.0 * d1 + two_u * e1 - e2)


@numba.njit(cache=True, error_model="numpy", inline="always")
def locked_clenshaw_end(u: float, b1: float, d1: float, d2: float, e1: float,
                        e2: float) -> tuple[float, float]:
    """dG/du and d2G/du2 from the recurrence's last terms (G = a_0 + u b_1 - b_2)."""
    return b1 + u * d1 - d2, 2.0 * d1 + u * e1 - e2


@numba.njit(cache=True, error_model="numpy", inline="always")
def locked_finish(pressure_span_n_per_m: float, x_max: float, xi: float, past_x: float,
                  x_c: float, x_cc: float, beyond: float, valid: bool, g_u: float,
                  g_uu: float) -> tuple[float, float]:
    """F [N] and dF/dc [N/m] from dG/du and d2G/du2 at :func:`locked_map`'s point."""
    g_x = 4.0 * xi * g_u / x_max
    g_xx = (16.0 * xi * xi * g_uu + 4.0 * g_u) / (x_max * x_max)
    g_x = g_x + g_xx * past_x
    force = pressure_span_n_per_m * g_x * x_c
    stiffness = pressure_span_n_per_m * (g_xx * x_c * x_c + g_x * x_cc)
    if not valid:
        return math.nan, math.nan
    return force + stiffness * beyond, stiffness


@numba.njit(cache=True, error_model="numpy", inline="always")
def locked_force_and_stiffness(offset_m: float, pressure_span_n_per_m: float,
                               contact_m: float, x_max: float,
                               row: FloatArray) -> tuple[float, float]:
    """F [N] and dF/dc [N/m] at yaw 0 from the table's yaw-0 series, compiled and scalar.

    ``pressure_span_n_per_m = pi rho U^2 H``; ``row[k]`` multiplies ``T_2k(x / x_max)``;
    ``contact_m`` = C(0). The map and the Taylor continuation are
    :func:`evaluate_table`'s at psi = 0 (with the separate, longer yaw-0 series).
    From :data:`CONTACT_RATIO_LIMIT` of contact on (an RK4 stage can pass it before the
    step's end finds the contact) F continues linearly with the stiffness there.
    """
    u, xi, past_x, x_c, x_cc, beyond, valid = locked_map(offset_m, contact_m, x_max)
    two_u = 2.0 * u
    b1 = b2 = d1 = d2 = e1 = e2 = 0.0
    for k in range(row.shape[0] - 1, 0, -1):
        b0, d0, e0 = locked_clenshaw_step(row[k], two_u, b1, b2, d1, d2, e1, e2)
        b1, b2, d1, d2, e1, e2 = b0, b1, d0, d1, e0, e1
    g_u, g_uu = locked_clenshaw_end(u, b1, d1, d2, e1, e2)
    return locked_finish(pressure_span_n_per_m, x_max, xi, past_x, x_c, x_cc, beyond, valid,
                         g_u, g_uu)


def _geometry_row(spec: TableSpec) -> FloatArray:
    return np.array([0.5 * spec.tunnel_width_m, 0.5 * spec.length_m, 0.5 * spec.width_m,
                     spec.corner_radius_m, 1.0 if spec.shape == "ellipse" else 0.0])


class SectionTable:
    """G and the blockage over (c, psi) for one section in one tunnel.

    Use :func:`load_or_build_table`. ``loads`` scales to a stream U, density rho, span H.
    """

    def __init__(self, spec: TableSpec, coefficients: FloatArray, blockage: FloatArray,
                 x_max: float, locked_row: FloatArray) -> None:
        self.spec = spec
        self.locked_row: FloatArray = np.ascontiguousarray(locked_row, dtype=float)
        self.coefficients = np.ascontiguousarray(coefficients, dtype=float)
        self.blockage = np.ascontiguousarray(blockage, dtype=float)
        self.x_max = float(x_max)
        self.geometry = _geometry_row(spec)

    def contact_offset_m(self, yaw_rad: float) -> float:
        """The centre offset at which the section touches a wall at yaw psi [m]."""
        return 0.5 * self.spec.tunnel_width_m - self.spec.section.half_extent_m(yaw_rad)

    def evaluate(self, offset_m: float, yaw_rad: float) -> TableLoads:
        """G and its derivatives at real (c, psi) (NaN at or beyond contact)."""
        values = evaluate_table(self.coefficients, self.blockage, self.x_max, self.geometry,
                                float(offset_m), float(yaw_rad))
        return TableLoads(*(float(value.real) for value in values))

    def evaluate_complex(self, offset_m: complex,
                         yaw_rad: complex) -> tuple[complex, complex, complex, complex, complex]:
        """As :meth:`evaluate` at complex (c, psi), for complex-step derivatives."""
        values: tuple[complex, complex, complex, complex, complex] = evaluate_table(
            self.coefficients, self.blockage, self.x_max, self.geometry, complex(offset_m),
            complex(yaw_rad))
        return values

    def save(self, path: Path) -> None:
        """Write an .npz (atomically: a killed build leaves no half file)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.partial.npz")
        np.savez(partial, coefficients=self.coefficients, blockage=self.blockage,
                 x_max=self.x_max, locked_row=self.locked_row,
                 spec=json.dumps(asdict(self.spec), sort_keys=True))
        partial.replace(path)

    @classmethod
    def load(cls, path: Path, spec: TableSpec) -> SectionTable:
        """Read a table written by :meth:`save` for ``spec``.

        Raises
        ------
        SlungSimError
            If the file is unreadable or was written for another spec.
        """
        try:
            with np.load(path) as data:
                stored = json.loads(str(data["spec"]))
                coefficients, blockage = data["coefficients"], data["blockage"]
                x_max = float(data["x_max"])
                locked_row = data["locked_row"]
        except (OSError, ValueError, KeyError) as error:
            raise SlungSimError(f"section table {path}: unreadable ({error})") from error
        if stored != asdict(spec):
            raise SlungSimError(f"section table {path} was built for {stored}, not {asdict(spec)}")
        return cls(spec, coefficients, blockage, x_max, locked_row)


class TableSample(NamedTuple):
    """One solve of a table build (kept for its checks)."""

    offset_m: float
    yaw_rad: float
    dipole_per_stream_m2: float
    blockage_velocity_ratio: float
    node_count: int


def node_count_for_gap(section: Section, gap_m: float) -> int:
    """Nodes enough to resolve a gap: the mid-side spacing at most half the gap."""
    perimeter = 2.0 * (section.length_m + section.width_m)
    wanted = 2.0 * perimeter / (0.5 * max(gap_m, 1e-12))
    rounded = 100 * math.ceil(wanted / 100.0)
    return int(min(MAX_NODES, max(MIN_NODES, rounded)))


def _solver_for_gap(solvers: dict[int, SectionSolver], section: Section, tunnel_width_m: float,
                    gap_m: float) -> SectionSolver:
    """A solver with nodes enough for the gap, one per node count (kept in ``solvers``)."""
    count = node_count_for_gap(section, gap_m)
    solver = solvers.get(count)
    if solver is None:
        solver = solvers[count] = SectionSolver(discretize(section, count), tunnel_width_m)
    return solver


def build_table(spec: TableSpec) -> tuple[SectionTable, list[TableSample]]:
    """Solve on the tensor Chebyshev grid and fit the series (a few hundred solves)."""
    section = spec.section
    tunnel = spec.tunnel_width_m
    contact_max = 0.5 * tunnel - section.half_extent_m(0.0)
    if contact_max <= spec.resolved_minimum_gap_m:
        raise SlungSimError(f"the section {section} does not fit the tunnel {tunnel!r} m")
    x_max = (2.0 / math.pi) * math.asin(1.0 - spec.resolved_minimum_gap_m / contact_max)
    n_off, n_yaw = spec.offset_terms, spec.yaw_terms
    xi = _chebyshev_points(2 * n_off)[:n_off]  # the positive half (G is even in x)
    eta = _chebyshev_points(n_yaw)
    yaws = 0.25 * math.pi * (eta + 1.0)
    solvers: dict[int, SectionSolver] = {}
    values = np.empty((n_off, n_yaw))
    blockage = np.empty((n_off, n_yaw))
    samples: list[TableSample] = []
    for j, yaw in enumerate(yaws):
        contact = 0.5 * tunnel - section.half_extent_m(float(yaw))
        for i, point in enumerate(xi):
            offset = contact * math.sin(0.5 * math.pi * x_max * point)
            solver = _solver_for_gap(solvers, section, tunnel, contact - offset)
            solution = solver.solve(State(offset, float(yaw)), 1.0 + 0j)
            values[i, j] = solution.dipole_m3_s.real
            blockage[i, j] = solution.blockage_velocity_ratio()
            samples.append(TableSample(offset, float(yaw), values[i, j], blockage[i, j],
                                       solver.nodes.node_count))
    # The yaw-0 series alone, with more terms (the locked-yaw model's force law).
    n_locked = spec.locked_terms
    xi_locked = _chebyshev_points(2 * n_locked)[:n_locked]
    contact = 0.5 * tunnel - section.half_extent_m(0.0)
    locked_values = np.empty(n_locked)
    for i, point in enumerate(xi_locked):
        offset = contact * math.sin(0.5 * math.pi * x_max * point)
        solver = _solver_for_gap(solvers, section, tunnel, contact - offset)
        locked_values[i] = solver.solve(State(offset, 0.0), 1.0 + 0j).dipole_m3_s.real
    locked_row = np.asarray(np.linalg.solve(
        np.polynomial.chebyshev.chebvander(xi_locked, 2 * n_locked - 1)[:, ::2], locked_values),
        dtype=np.float64)
    # Even series in xi: T_2k at the positive half of the 2 n_off Chebyshev points.
    even = np.polynomial.chebyshev.chebvander(xi, 2 * n_off - 1)[:, ::2]
    yaw_basis = np.polynomial.chebyshev.chebvander(eta, n_yaw - 1)
    solve_offset = np.linalg.inv(even)
    solve_yaw = np.linalg.inv(yaw_basis)
    coefficients = solve_offset @ values @ solve_yaw.T
    blockage_coefficients = solve_offset @ blockage @ solve_yaw.T
    return SectionTable(spec, coefficients, blockage_coefficients, x_max, locked_row), samples


def load_or_build_table(spec: TableSpec, *, say: object = None) -> SectionTable:
    """The cached table for ``spec``, built (and cached) on a miss.

    ``say``, if callable, gets one line before a build (it takes minutes).
    """
    path = cache_directory() / f"{spec.key()}.npz"
    if path.exists():
        try:
            return SectionTable.load(path, spec)
        except SlungSimError:
            pass  # a stale or damaged file: rebuild it below
    if callable(say):
        say(f"building the section wall table for {spec} (once; cached in {path})")
    table, _ = build_table(spec)
    try:
        table.save(path)
    except OSError as error:
        if callable(say):
            say(f"could not cache the section table in {path}: {error}")
    return table


def box_table_spec(length_m: float, width_m: float, tunnel_width_m: float,
                   corner_radius_m: float = 0.0, shape: str = "rectangle") -> TableSpec:
    """The default table spec of a box section in a tunnel (the presets' table)."""
    return TableSpec(shape, float(length_m), float(width_m), float(corner_radius_m),
                     float(tunnel_width_m))


@functools.lru_cache(maxsize=32)
def cached_table(spec: TableSpec) -> SectionTable:
    """:func:`load_or_build_table` once per process and spec (a run reads it once)."""
    import sys

    def say(line: str) -> None:
        print(f"slung_sim: {line}", file=sys.stderr, flush=True)
    return load_or_build_table(spec, say=say)
