"""The load: a box on a single rigid sling, swinging laterally as a compound pendulum.

Box geometry and the centre's kinematics, the moment of inertia about the pivot, the
equation of motion ``I_P theta'' = -m g l sin(theta) - c theta' + l cos(theta) F``
(:class:`PendulumParameters`), the sling length that gives a frequency, and the exact
large-amplitude period. Frame, signs and derivations: docs/physics.md, "The load".
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.special

from slung_sim.errors import SlungSimError

#: Standard gravity [m/s^2].
STANDARD_GRAVITY_M_S2: float = 9.80665


def box_centroidal_inertia_kg_m2(mass_kg: float, box_width_m: float, box_height_m: float) -> float:
    """Moment of inertia of a uniform box about its centre, about the stream (x) axis.

    Parameters
    ----------
    mass_kg : float
        Box mass [kg].
    box_width_m, box_height_m : float
        Box dimensions across the stream (y) and vertically (z) [m].

    Returns
    -------
    float
        ``m (w^2 + H^2) / 12`` [kg m^2].
    """
    return mass_kg * (box_width_m ** 2 + box_height_m ** 2) / 12.0


def centre_distance_m(sling_length_m: float, box_height_m: float) -> float:
    """Distance from the pivot to the box centre, ``sling + H/2`` [m]."""
    return sling_length_m + 0.5 * box_height_m


def centre_kinematics(centre_distance_m: float, swing_angle_rad: float,
                      swing_rate_rad_s: float) -> tuple[float, float, float, float]:
    """Position and velocity of the box centre in the tunnel frame (REP 103, pivot origin).

    ``y = l sin(theta)``, ``z = -l cos(theta)``, and their time derivatives; the swing
    has no x component. A non-finite angle gives NaN for all four (not measured).

    Returns
    -------
    tuple of float
        ``(y [m], z [m], dy/dt [m/s], dz/dt [m/s])``.
    """
    if not math.isfinite(swing_angle_rad):
        return (math.nan,) * 4
    sin_angle, cos_angle = math.sin(swing_angle_rad), math.cos(swing_angle_rad)
    return (centre_distance_m * sin_angle, -centre_distance_m * cos_angle,
            centre_distance_m * cos_angle * swing_rate_rad_s,
            centre_distance_m * sin_angle * swing_rate_rad_s)


def inertia_about_pivot_kg_m2(mass_kg: float, box_width_m: float, box_height_m: float,
                              centre_distance: float) -> float:
    """Compound-pendulum moment of inertia about the pivot (parallel-axis theorem) [kg m^2]."""
    return box_centroidal_inertia_kg_m2(mass_kg, box_width_m, box_height_m) \
        + mass_kg * centre_distance ** 2


def sling_length_for_frequency(frequency_rad_s: float, box_width_m: float, box_height_m: float,
                               gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> float:
    """Sling length that gives a compound pendulum the small-angle frequency asked for.

    Parameters
    ----------
    frequency_rad_s : float
        Target small-angle frequency omega_0 [rad/s].
    box_width_m, box_height_m : float
        Box dimensions across the stream and vertically [m]; the inertia comes from them.
    gravity_m_s2 : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float
        Sling length from the pivot to the top face [m]: the long root of
        ``omega_0^2 l^2 - g l + omega_0^2 r_g^2 = 0`` (docs/physics.md, "The load"),
        minus half the box height.

    Raises
    ------
    SlungSimError
        If no real sling length gives that frequency, or it would be negative.
    """
    radius_of_gyration_sq = (box_width_m ** 2 + box_height_m ** 2) / 12.0
    omega_sq = frequency_rad_s ** 2
    discriminant = gravity_m_s2 ** 2 - 4.0 * omega_sq ** 2 * radius_of_gyration_sq
    if not (frequency_rad_s > 0.0) or discriminant < 0.0:
        raise SlungSimError(
            f"frequency_rad_s={frequency_rad_s!r}: no compound pendulum of this box "
            f"(width {box_width_m} m, height {box_height_m} m) swings that fast")
    centre = (gravity_m_s2 + math.sqrt(discriminant)) / (2.0 * omega_sq)
    sling = centre - 0.5 * box_height_m
    if sling <= 0.0:
        raise SlungSimError(
            f"frequency_rad_s={frequency_rad_s!r} needs a pivot inside the box "
            f"(sling length {sling} m)")
    return sling


@dataclass(frozen=True)
class PendulumParameters:
    """What the equation of motion needs, in SI units.

    Attributes
    ----------
    mass_kg : float
        Load mass m [kg].
    centre_distance_m : float
        Pivot to box centre, l [m].
    inertia_about_pivot_kg_m2 : float
        I_P [kg m^2].
    damping_n_m_s_per_rad : float
        Linear damper c [N m s/rad]; its moment is ``-c theta'``.
    gravity_m_s2 : float
        g [m/s^2].
    """

    mass_kg: float
    centre_distance_m: float
    inertia_about_pivot_kg_m2: float
    damping_n_m_s_per_rad: float = 0.0
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2

    @property
    def small_angle_frequency_rad_s(self) -> float:
        """``sqrt(m g l / I_P)`` [rad/s]."""
        return math.sqrt(self.mass_kg * self.gravity_m_s2 * self.centre_distance_m
                         / self.inertia_about_pivot_kg_m2)

    def exact_period_s(self, amplitude_rad: float) -> float:
        """Exact undamped large-amplitude period ``4 K(sin(theta0/2)) / omega_0`` [s].

        ``K`` is the complete elliptic integral of the first kind with modulus
        ``k = sin(theta0/2)`` (scipy's ``ellipk`` takes the parameter ``m = k^2``).
        """
        modulus = math.sin(0.5 * amplitude_rad)
        return 4.0 * float(scipy.special.ellipk(modulus ** 2)) / self.small_angle_frequency_rad_s

    def angular_acceleration(self, angle_rad: float, rate_rad_s: float,
                             lateral_force_n: float) -> float:
        """theta'' [rad/s^2] from the equation of motion (the module docstring's)."""
        length = self.centre_distance_m
        moment = (-self.mass_kg * self.gravity_m_s2 * length * math.sin(angle_rad)
                  - self.damping_n_m_s_per_rad * rate_rad_s
                  + length * math.cos(angle_rad) * lateral_force_n)
        return moment / self.inertia_about_pivot_kg_m2

    def mechanical_energy_j(self, angle_rad: npt.ArrayLike,
                            rate_rad_s: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Kinetic plus gravitational energy, zero at rest hanging [J]; works on arrays."""
        return (0.5 * self.inertia_about_pivot_kg_m2 * np.square(rate_rad_s)
                + self.mass_kg * self.gravity_m_s2 * self.centre_distance_m
                * (1.0 - np.cos(angle_rad)))
