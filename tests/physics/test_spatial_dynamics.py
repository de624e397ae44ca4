"""Roll, pitch and yaw (physics/spatial): invariants, the conical orbit, the trailing angle,
the planar limits, and locked pitch = today's model bit for bit."""
from __future__ import annotations

import math

import numpy as np
import pytest

from slung_sim.physics.presets import ExperimentConfig, load_parameter_file, preset_path
from slung_sim.physics.spatial.dynamics import SpatialModel, SpatialState
from slung_sim.physics.spatial.equilibrium import at_trailing_angle, trailing_pitch_rad
from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode
from slung_sim.physics.spatial.simulate import simulate_spatial
from slung_sim.physics.spatial.walls import StripWalls
from slung_sim.physics.yaw.dynamics import Scheme, YawConfig, simulate_coupled

FREE = PitchConfig(mode=PitchMode.FREE)


@pytest.fixture(scope="module")
def preset() -> ExperimentConfig:
    return ExperimentConfig.from_parameters(load_parameter_file(preset_path("conex_42in")))


def _states(run: object) -> list[SpatialState]:
    columns = [getattr(run, name) for name in SpatialState._fields]
    return [SpatialState(*(float(c[k]) for c in columns)) for k in range(len(columns[0]))]


def _drifts(config: ExperimentConfig, yaw: YawConfig, pitch: PitchConfig) -> tuple[float, float]:
    run = simulate_spatial(config, yaw, pitch)
    assert run.status == 0 and run.time_s[-1] == pytest.approx(config.duration_s)
    model = SpatialModel(config, yaw, pitch)
    states = _states(run)
    energy = np.array([model.energy_j(s) for s in states])
    momentum = np.array([model.vertical_angular_momentum(s) for s in states])
    return (float(np.max(np.abs(energy - energy[0])) / energy[0]),
            float(np.max(np.abs(momentum - momentum[0])) / abs(momentum[0])))


def test_no_air_keeps_energy_and_vertical_momentum(preset: ExperimentConfig) -> None:
    """A swivel, no air, L != w: E and L_z kept to 1e-9 over 50 s; the drift falls ~dt^4."""
    assert preset.box_length_m != preset.box_width_m
    pitch = PitchConfig(mode=PitchMode.FREE, initial_pitch_rad=0.5, initial_pitch_rate_rad_s=1.0)
    yaw = YawConfig(initial_yaw_rad=0.3, initial_yaw_rate_rad_s=3.0)
    still = preset.replace(wall_model="none", freestream_speed_m_s=0.0, duration_s=50.0,
                           initial_angle_rad=0.6, dt_s=0.001)
    fine = _drifts(still, yaw, pitch)
    assert fine[0] < 1e-9 and fine[1] < 1e-9
    coarse = _drifts(still.replace(dt_s=0.002), yaw, pitch)
    # RK4: the momentum's drift falls as dt^4 (16), the energy's between dt^4 and dt^5.
    assert 12.0 < coarse[1] / fine[1] < 24.0
    assert 12.0 < coarse[0] / fine[0] < 40.0


@pytest.mark.parametrize("axial_spin_rad_s", [0.0, 6.0, -6.0])
def test_conical_orbit_turns_at_the_exact_rate(preset: ExperimentConfig,
                                               axial_spin_rad_s: float) -> None:
    """Square box: I_perp Omega^2 cos(a) - C Omega sigma = m g l (sigma the spin about the
    body z axis; sigma = 0 gives Omega^2 = m g l / (I_perp cos a))."""
    config = preset.replace(wall_model="none", freestream_speed_m_s=0.0, duration_s=5.0,
                            box_length_m=preset.box_width_m, initial_angle_rad=0.0)
    model = SpatialModel(config, YawConfig(), FREE)
    cone = 0.4
    perpendicular = config.resolved_inertia_about_pivot_kg_m2
    axial = config.mass_kg * 2.0 * config.box_width_m ** 2 / 12.0
    assert model.inertia_a == model.inertia_b
    weight_moment = config.mass_kg * config.gravity_m_s2 * config.centre_distance_m
    a, b = perpendicular * math.cos(cone), -axial * axial_spin_rad_s
    rate = (-b + math.sqrt(b * b + 4.0 * a * weight_moment)) / (2.0 * a)
    if axial_spin_rad_s == 0.0:
        assert rate == pytest.approx(math.sqrt(weight_moment / (perpendicular * math.cos(cone))),
                                     rel=1e-14)
    swing_rate = rate * math.tan(cone)
    pitch = PitchConfig(mode=PitchMode.FREE, initial_pitch_rad=cone)
    yaw = YawConfig(initial_yaw_rate_rad_s=axial_spin_rad_s + swing_rate * math.sin(cone))
    run = simulate_spatial(config.replace(initial_rate_rad_s=swing_rate), yaw, pitch)
    assert run.status == 0
    cos_theta = np.cos(run.pitch_angle_rad)
    cone_angle = np.arccos(cos_theta * np.cos(run.swing_angle_rad))
    azimuth = np.unwrap(np.arctan2(cos_theta * np.sin(run.swing_angle_rad),
                                   np.sin(run.pitch_angle_rad)))
    assert np.max(np.abs(cone_angle - cone)) < 1e-9
    assert np.max(np.abs(azimuth - rate * run.time_s)) < 1e-8
    assert azimuth[-1] > 2.0 * math.pi       # more than a turn


@pytest.mark.parametrize("wall_model", ["paper", "none", "images", "section"])
def test_trailing_angle_is_atan_drag_over_weight(preset: ExperimentConfig, wall_model: str) -> None:
    config = preset.replace(wall_model=wall_model)
    blockage = 0.0 if wall_model == "none" else float(np.real(
        StripWalls(config, YawConfig()).loads(0.0, 0.0, 0.0).blockage_velocity_ratio))
    if wall_model != "none":
        assert blockage > 0.0
    drag = (0.5 * config.air_density_kg_m3 * config.freestream_speed_m_s ** 2
            * (1.0 + blockage) ** 2 * FREE.drag_coefficient * config.box_width_m
            * config.box_height_m)
    weight = config.mass_kg * config.gravity_m_s2
    theta = trailing_pitch_rad(config, YawConfig(), FREE)
    assert theta == pytest.approx(math.atan(drag / weight), abs=1e-12)
    # At rest there, every acceleration is 0.
    model = SpatialModel(config, YawConfig(), FREE)
    derivative = model.derivative(SpatialState(0.0, 0.0, theta, 0.0, 0.0, 0.0))
    assert max(abs(complex(v)) for v in derivative) < 1e-12
    start = at_trailing_angle(config, YawConfig(), PitchConfig())
    assert start.mode is PitchMode.FREE and start.initial_pitch_rad == theta


def test_broadside_trailing_uses_the_long_side(preset: ExperimentConfig) -> None:
    config = preset.replace(wall_model="none")
    drag = (0.5 * config.air_density_kg_m3 * config.freestream_speed_m_s ** 2
            * FREE.drag_coefficient * config.box_length_m * config.box_height_m)
    theta = trailing_pitch_rad(config, YawConfig(), FREE, 0.5 * math.pi)
    assert theta == pytest.approx(math.atan(drag / (config.mass_kg * config.gravity_m_s2)),
                                  abs=1e-12)


@pytest.mark.parametrize("yaw", [YawConfig(locked=True), YawConfig(initial_yaw_rad=0.2)])
@pytest.mark.parametrize("scheme", [Scheme.STAGED, Scheme.HELD])
def test_locked_pitch_is_simulate_coupled_bit_for_bit(preset: ExperimentConfig, yaw: YawConfig,
                                                      scheme: Scheme) -> None:
    config = preset.replace(duration_s=3.0)
    if not yaw.locked:
        config = config.replace(forcing="none")
    else:
        config = config.replace(forcing="wall_derivative")
    spatial = simulate_spatial(config, yaw, PitchConfig(), scheme)
    coupled = simulate_coupled(config, yaw, scheme)
    for name in ("time_s", "swing_angle_rad", "swing_rate_rad_s", "yaw_angle_rad",
                 "yaw_rate_rad_s", "lateral_force_n", "yaw_moment_n_m"):
        assert np.array_equal(getattr(spatial, name), getattr(coupled, name), equal_nan=True)
    assert spatial.status == coupled.status and spatial.message == coupled.message
    assert not np.any(spatial.pitch_angle_rad) and not np.any(spatial.pitch_rate_rad_s)
    assert np.all(np.isnan(spatial.vertical_force_n)) and np.all(np.isnan(spatial.drag_force_n))


@pytest.mark.parametrize("yaw", [YawConfig(locked=True), YawConfig()])
def test_no_stream_free_pitch_stays_planar(preset: ExperimentConfig, yaw: YawConfig) -> None:
    """Freestream 0, theta = theta' = 0 (and psi = psi' = 0): pitch stays 0, the swing is
    the planar model's (walls are potential flow, so 0 with no stream)."""
    config = preset.replace(freestream_speed_m_s=0.0, duration_s=5.0, forcing="none",
                            damping_n_m_s_per_rad=0.002)
    spatial = simulate_spatial(config, yaw, FREE)
    planar = simulate_coupled(config, YawConfig(), Scheme.STAGED)
    assert not np.any(spatial.pitch_angle_rad) and not np.any(spatial.pitch_rate_rad_s)
    assert not np.any(spatial.yaw_angle_rad)
    assert np.max(np.abs(spatial.swing_angle_rad - planar.swing_angle_rad)) < 1e-12
    assert np.max(np.abs(spatial.swing_rate_rad_s - planar.swing_rate_rad_s)) < 1e-12


def test_zero_pitch_reduces_to_coupled_model(preset: ExperimentConfig) -> None:
    """theta = theta' = 0: roll and yaw accelerations are CoupledModel's (I_P(psi), gyro)."""
    from slung_sim.physics.yaw.dynamics import CoupledModel, State
    config = preset.replace(forcing="none", wall_model="images")
    yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=0.01)
    coupled, spatial = CoupledModel(config, yaw), SpatialModel(config, yaw, FREE.__class__(
        mode=PitchMode.FREE, drag_coefficient=0.0))
    planar = State(0.3, 0.8, 0.7, -1.1)
    state = SpatialState(0.3, 0.8, 0.0, 0.0, 0.7, -1.1)
    expected = coupled.derivative(planar)
    got = spatial.derivative(state)
    # T is CoupledModel's: the same energy; psi'' is the same (M_phipsi = 0 at theta = 0).
    assert abs(spatial.energy_j(state) - coupled.energy_j(planar)) < 1e-13
    assert abs(got[5] - expected[3]) < 1e-12 * abs(expected[3])
    # The roll equation is CoupledModel's plus the product of inertia's pull from the
    # (free) pitch: I_P(psi) phi'' + M_phitheta theta'' = I_P(psi) phi''_planar.
    inertia, _ = coupled.roll_inertia(0.7)
    _, _, m_pt, _, _ = spatial.mass_matrix(0.0, 0.7)
    assert m_pt != 0.0 and got[3] != 0.0
    assert abs(inertia * (got[1] - expected[1]) + m_pt * got[3]) < 1e-13 * abs(inertia
                                                                                 * expected[1])


def test_drag_damps_the_swing_and_the_pitch(preset: ExperimentConfig) -> None:
    """Drag along the relative wind takes energy: started off the trailing angle, the
    pitch settles toward it."""
    config = preset.replace(wall_model="none", duration_s=20.0, initial_angle_rad=0.0)
    theta = trailing_pitch_rad(config, YawConfig(), FREE)
    pitch = PitchConfig(mode=PitchMode.FREE, initial_pitch_rad=theta + 0.1)
    run = simulate_spatial(config, YawConfig(locked=True), pitch)
    first = np.max(np.abs(run.pitch_angle_rad[:2000] - theta))
    last = np.max(np.abs(run.pitch_angle_rad[-2000:] - theta))
    assert last < 0.8 * first


class _ToyClosedWalls:
    """A closed-section stand-in: V = k_y c^2/2 + k_z rise^2/2 + k_psi sin^2(psi)/2 (analytic)."""

    has_floor_and_ceiling = True

    def __init__(self, k_y: float, k_z: float, k_psi: float) -> None:
        self.k = (k_y, k_z, k_psi)

    def loads(self, c: complex, rise: complex, psi: complex):  # type: ignore[no-untyped-def]
        from slung_sim.physics.walls.spatial import SpatialWallLoads
        k_y, k_z, k_psi = self.k
        s = np.sin(psi)
        return SpatialWallLoads(-k_y * c, -k_z * rise, -k_psi * s * np.cos(psi),
                                0.5 * (k_y * c * c + k_z * rise * rise + k_psi * s * s),
                                0.01 + 0.0 * rise)

    def contact_margin_m(self, c: float, rise: float, psi: float) -> float:
        return 1.0 - abs(c) - abs(rise)


def _toy(k: tuple[float, float, float]) -> object:
    from slung_sim.physics.walls.spatial import SpatialWallModel
    toy = _ToyClosedWalls(*k)
    SpatialWallModel.register(_ToyClosedWalls)
    return toy


def test_vertical_wall_force_is_conservative(preset: ExperimentConfig) -> None:
    """Walls with a floor (a toy potential): with C_D = 0 the energy is kept, so the
    vertical force and the yaw moment enter with the right signs and lever arms."""
    config = preset.replace(wall_model="none", duration_s=10.0, initial_angle_rad=0.5)
    pitch = PitchConfig(mode=PitchMode.FREE, drag_coefficient=0.0, initial_pitch_rad=0.4)
    yaw = YawConfig(initial_yaw_rad=0.4, initial_yaw_rate_rad_s=1.0)
    model = SpatialModel(config, yaw, pitch, walls=_toy((3.0, 40.0, 0.05)))  # type: ignore[arg-type]
    state = model.initial_state()
    start = model.energy_j(state)
    from slung_sim.physics.spatial.dynamics import rk4
    for _ in range(5000):
        state = rk4(state, 0.001, model.derivative)
    assert abs(model.energy_j(state) - start) < 1e-10 * start
    assert abs(state.pitch_angle_rad - 0.4) > 1e-3      # it moved


def test_trailing_angle_with_a_floor_is_solved(preset: ExperimentConfig) -> None:
    from slung_sim.physics.spatial.equilibrium import trailing_pitch_of
    model = SpatialModel(preset, YawConfig(), FREE, walls=_toy((0.0, 40.0, 0.0)))  # type: ignore[arg-type]
    theta = trailing_pitch_of(model)
    drag = float(np.real(model.loads(SpatialState(0.0, 0.0, theta, 0.0, 0.0, 0.0)).drag_force_n))
    rise = preset.centre_distance_m * (1.0 - math.cos(theta))
    # l (D cos theta + F_z sin theta) = m g l sin theta with F_z = -k_z rise.
    residual = drag * math.cos(theta) - (40.0 * rise + model.weight_n) * math.sin(theta)
    assert abs(residual) < 1e-13 and 0.0 < theta < math.atan(drag / model.weight_n)
