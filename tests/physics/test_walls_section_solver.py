"""The boundary-integral section solver against exact results and invariants.

Closed forms: the ellipse in free air (Joukowski: dipole, Munk moment, no force); the
classical added mass of a square (4.754 rho a^2); the circle in the channel against an
independent multipole series with the channel's image functions. Invariants: no flux
through either wall; Lagally, Blasius on a contour in the fluid and the surface pressure
give one force and moment; the loads derive from V = -pi rho U mu_x.
"""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.walls.section.contour import Section, SectionShape, discretize
from slung_sim.physics.walls.section.loads import free_added_mass, section_loads
from slung_sim.physics.walls.section.solver import SectionSolver, State, regular_coth

RHO = 1.225
U = 6.7056
LENGTH, WIDTH = 0.22167272727272727, 0.16625454545454546
TUNNEL = 1.0668
ELLIPSE = Section(SectionShape.ELLIPSE, LENGTH, WIDTH)
RECTANGLE = Section(SectionShape.RECTANGLE, LENGTH, WIDTH)


@pytest.fixture(scope="module")
def free_ellipse():
    return SectionSolver(discretize(ELLIPSE, 128), math.inf)


@pytest.mark.parametrize("yaw_deg", [0.0, 17.0, 45.0, 72.5, 90.0, 133.0])
def test_ellipse_in_free_air_matches_the_closed_forms(free_ellipse, yaw_deg):
    """mu = (R diag(m11 + S, m22 + S) R^T / 2 pi) U with m11 = pi b^2, m22 = pi a^2;
    Munk moment -(m22 - m11) rho U^2 sin psi cos psi ... as -2 pi rho U mu_y; no force."""
    a, b = 0.5 * LENGTH, 0.5 * WIDTH
    yaw = math.radians(yaw_deg)
    m11, m22, area = math.pi * b * b, math.pi * a * a, math.pi * a * b
    mu_x = U * (m11 * math.cos(yaw) ** 2 + m22 * math.sin(yaw) ** 2 + area) / (2 * math.pi)
    mu_y = U * (m11 - m22) * math.sin(yaw) * math.cos(yaw) / (2 * math.pi)
    loads = section_loads(free_ellipse, State(0.0, yaw), U, RHO)
    scale = U * a * a
    assert abs(loads.dipole_m3_s - complex(mu_x, mu_y)) < 1e-12 * scale
    moment = -2.0 * math.pi * RHO * U * mu_y
    moment_scale = RHO * U * U * a * a
    assert loads.yaw_moment_n_m_per_m == pytest.approx(moment, abs=1e-12 * moment_scale)
    assert abs(loads.lateral_force_n_per_m) < 1e-12 * RHO * U * U * a
    assert abs(loads.drag_n_per_m) < 1e-12 * RHO * U * U * a
    assert loads.blockage_velocity_ratio == 0.0


def test_circle_in_free_air_is_the_doublet(free_ellipse):
    radius = 0.1
    solver = SectionSolver(discretize(Section(SectionShape.ELLIPSE, 2 * radius, 2 * radius), 64),
                           math.inf)
    loads = section_loads(solver, State(0.3, 0.7), U, RHO)
    assert abs(loads.dipole_m3_s - U * radius ** 2) < 1e-12 * U * radius ** 2
    assert abs(loads.yaw_moment_n_m_per_m) < 1e-12 * RHO * U * U * radius ** 2


def _derivative_polynomials(count):
    """Integer coefficients of p_k with d^k f / dw^k = p_k(f) for f' = 1 - f^2."""
    polys = [np.polynomial.Polynomial([0, 1])]
    for _ in range(count):
        p = polys[-1]
        polys.append(p.deriv() * np.polynomial.Polynomial([1, 0, -1]))
    return polys


def _multipole_circle(radius, offset, width, orders=24, points=192):
    """Circle of radius a at i c in the channel: W = sum a_n P_n + conj(a_n) Q_n, with
    P_n the periodic images of (z - i c)^-n (derivatives of alpha coth) and Q_n their
    reflections (of alpha tanh(alpha (z + i c))); stream function constant on the circle.

    Returns (dipole, lateral force per span, images' u at the centre) for U = 1, rho = 1.
    """
    alpha = 0.5 * math.pi / width
    polys = _derivative_polynomials(orders + 1)
    theta = 2 * math.pi * np.arange(points) / points
    z = 1j * offset + radius * np.exp(1j * theta)
    coth = 1 / np.tanh(alpha * (z - 1j * offset))
    tanh = np.tanh(alpha * (z + 1j * offset))

    def basis(k, f):  # a^n P_n = a^n (-1)^(n-1)/(n-1)! alpha^n p_{n-1}(f), n = k + 1
        return (-1) ** k / math.factorial(k) * (alpha * radius) ** (k + 1) * polys[k](f)

    columns = []
    for k in range(orders):
        p, q = basis(k, coth), basis(k, tanh)
        columns += [np.imag(p + q), np.real(p - q)]
    columns.append(-np.ones(points))
    matrix = np.column_stack(columns)
    rhs = -np.imag(z)
    solution, *_ = np.linalg.lstsq(matrix, rhs, rcond=None)
    b = solution[0:-1:2] + 1j * solution[1:-1:2]  # b_n = a_n / a^n
    # W' on the circle and the images' part.
    velocity = np.ones(points, dtype=complex)
    singular = np.zeros(points, dtype=complex)
    for k in range(orders):
        n = k + 1
        dp = (-1) ** k / math.factorial(k) * alpha ** (n + 1) * radius ** n * polys[n](coth)
        dq = (-1) ** k / math.factorial(k) * alpha ** (n + 1) * radius ** n * polys[n](tanh)
        velocity += b[k] * dp + np.conj(b[k]) * dq
        singular += -n * b[k] * radius ** n / (z - 1j * offset) ** (n + 1)
    dz = 1j * (z - 1j * offset) * (2 * math.pi / points)
    force_conj = 0.5j * np.sum(velocity ** 2 * dz)
    images_u = np.mean(velocity - 1.0 - singular).real
    return b[0] * radius, -force_conj.imag, images_u


@pytest.mark.parametrize("offset_fraction", [0.0, 0.1, 0.25, 0.35])
def test_circle_in_the_channel_matches_the_multipole_series(offset_fraction):
    radius = 0.12
    width = TUNNEL
    offset = offset_fraction * width
    dipole, force, images_u = _multipole_circle(radius, offset, width)
    solver = SectionSolver(discretize(Section(SectionShape.ELLIPSE, 2 * radius, 2 * radius), 256),
                           width)
    loads = section_loads(solver, State(offset, 0.4), 1.0, 1.0)
    assert abs(loads.dipole_m3_s - dipole) < 1e-12 * radius ** 2
    scale = radius ** 4 / width ** 3
    assert loads.lateral_force_n_per_m == pytest.approx(force, rel=1e-12, abs=1e-12 * scale)
    assert loads.blockage_velocity_ratio == pytest.approx(images_u, abs=1e-12 * radius ** 2
                                                          / width ** 2)
    assert abs(loads.yaw_moment_n_m_per_m) < 1e-13 * radius ** 2  # a circle has none
    if offset_fraction > 0.0:
        assert force > 0.0  # toward the nearer wall


@pytest.mark.parametrize("section", [ELLIPSE, RECTANGLE,
                                     Section(SectionShape.RECTANGLE, LENGTH, WIDTH, 0.01)],
                         ids=["ellipse", "rectangle", "rounded"])
def test_no_flux_through_either_wall_and_lagally_equals_blasius(section):
    solver = SectionSolver(discretize(section, 400), TUNNEL)
    solution = solver.solve(State(0.3 * TUNNEL, 0.26), complex(U))
    for wall in (1.0, -1.0):
        assert solution.wall_flux_m2_s(wall, 5.0) < 1e-13 * U * TUNNEL
    force = solution.lagally_force_n_per_m(RHO)
    moment = solution.lagally_moment_n_m_per_m(RHO)
    blasius_force, blasius_moment = solution.blasius_n_per_m(RHO, 0.19, 2048)
    scale = abs(force)
    assert abs(blasius_force - force) < 1e-12 * scale
    assert blasius_moment == pytest.approx(moment, abs=1e-12 * abs(moment))
    assert abs(force.real) < 1e-8 * scale  # no drag (to the discretization at sharp corners)


@pytest.mark.parametrize("yaw", [0.0, 0.5, 1.2])
def test_surface_pressure_equals_lagally_on_the_ellipse_in_the_channel(yaw):
    solver = SectionSolver(discretize(ELLIPSE, 256), TUNNEL)
    solution = solver.solve(State(0.2 * TUNNEL, yaw), complex(U))
    force, moment = solution.pressure_integral_n_per_m(RHO)
    lagally = solution.lagally_force_n_per_m(RHO)
    assert abs(force - lagally) < 1e-12 * RHO * U * U * LENGTH
    assert moment == pytest.approx(solution.lagally_moment_n_m_per_m(RHO),
                                   abs=1e-12 * RHO * U * U * LENGTH ** 2)


def test_square_added_mass_is_the_classical_value():
    """Square of side 2a: m = 4.754 rho a^2 (C_A = 1.5132), Wendel / Sedov."""
    half = 1.0
    added = free_added_mass(Section(SectionShape.RECTANGLE, 2 * half, 2 * half))
    assert added.along_m2 == pytest.approx(4.754 * half ** 2, abs=5e-4)
    assert added.across_m2 == pytest.approx(added.along_m2, rel=1e-12)


def test_added_mass_of_an_ellipse_is_exact():
    added = free_added_mass(ELLIPSE, 128)
    assert added.along_m2 == pytest.approx(math.pi * (0.5 * WIDTH) ** 2, rel=1e-12)
    assert added.across_m2 == pytest.approx(math.pi * (0.5 * LENGTH) ** 2, rel=1e-12)


def test_sharp_rectangle_converges_with_the_graded_mesh():
    """The wall force and moment at c = 0.3 h, psi = 15 deg: the change from N to 2N
    falls by more than 10 per doubling, and is below 1e-8 at N = 400."""
    state = State(0.3 * TUNNEL, math.radians(15.0))
    values = []
    for count in (100, 200, 400, 800):
        loads = section_loads(SectionSolver(discretize(RECTANGLE, count), TUNNEL), state, U, RHO)
        values.append((loads.lateral_force_n_per_m, loads.yaw_moment_n_m_per_m))
    values = np.array(values)
    changes = np.abs(np.diff(values, axis=0)) / np.abs(values[-1])
    assert np.all(changes[1:] < changes[:-1] / 10.0)
    assert np.all(changes[-1] < 1e-8)


@pytest.mark.parametrize(("offset_fraction", "yaw"), [(0.1, 0.0), (0.3, 0.26), (0.3, 0.785)])
def test_the_loads_derive_from_the_dipole_potential(offset_fraction, yaw):
    """F = -dV/dc, N = -dV/dpsi with V = -pi rho U mu_x, by a 4th-order central difference."""
    solver = SectionSolver(discretize(RECTANGLE, 400), TUNNEL)
    c = offset_fraction * TUNNEL
    loads = section_loads(solver, State(c, yaw), U, RHO)
    step = 1e-3

    def potential(dc, dpsi):
        return section_loads(solver, State(c + dc, yaw + dpsi), U, RHO).potential_j_per_m

    def slope(f):
        return (8 * (f(step) - f(-step)) - (f(2 * step) - f(-2 * step))) / (12 * step)
    assert -slope(lambda d: potential(d, 0.0)) == pytest.approx(loads.lateral_force_n_per_m,
                                                                rel=1e-7)
    assert -slope(lambda d: potential(0.0, d)) == pytest.approx(
        loads.yaw_moment_n_m_per_m, rel=1e-7, abs=1e-9 * abs(loads.lateral_force_n_per_m))


def test_regular_coth_series_matches_the_direct_form():
    v = np.array([0.3, 0.5 + 0.2j, 0.79, 0.81, 2.0 + 1.0j])
    assert np.allclose(regular_coth(1.0, v), 1 / np.tanh(v) - 1 / v, rtol=1e-14, atol=0)


def test_bad_sections_and_states_are_refused():
    with pytest.raises(SlungSimError, match="corner_radius_m"):
        Section(SectionShape.RECTANGLE, 1.0, 0.5, 0.3)
    with pytest.raises(SlungSimError, match="length_m"):
        Section(SectionShape.RECTANGLE, -1.0, 0.5)
    solver = SectionSolver(discretize(RECTANGLE, 64), TUNNEL)
    with pytest.raises(SlungSimError, match="crosses a wall"):
        solver.solve(State(0.5 * TUNNEL, 0.0))
