"""SpatialStepper + spatial_wall_loads (the graph's lockstep) = simulate_spatial(HELD), bit
for bit; the pitch parameters; the modes at zero speed against the closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.presets import ExperimentConfig, load_parameter_file, preset_path
from slung_sim.physics.spatial.dynamics import SpatialModel
from slung_sim.physics.spatial.modes import spatial_modes
from slung_sim.physics.spatial.parameters import (
    PITCH_PARAMETERS,
    PitchConfig,
    PitchMode,
    pitch_config_from_parameters,
    pitch_parameters,
)
from slung_sim.physics.spatial.simulate import simulate_spatial
from slung_sim.physics.spatial.stepper import SpatialStepper, spatial_wall_loads
from slung_sim.physics.yaw.dynamics import Scheme, YawConfig

FREE = PitchConfig(mode=PitchMode.FREE)


@pytest.fixture(scope="module")
def preset() -> ExperimentConfig:
    return ExperimentConfig.from_parameters(load_parameter_file(preset_path("conex_42in")))


@pytest.mark.parametrize("wall_model", ["paper", "section"])
@pytest.mark.parametrize("yaw", [YawConfig(initial_yaw_rad=0.3), YawConfig(locked=True)])
def test_lockstep_stepper_equals_offline_held_run(preset: ExperimentConfig, wall_model: str,
                                                  yaw: YawConfig) -> None:
    config = preset.replace(wall_model=wall_model, duration_s=2.0, initial_angle_rad=0.3)
    pitch = PitchConfig(mode=PitchMode.FREE, initial_pitch_rad=0.02)
    offline = simulate_spatial(config, yaw, pitch, Scheme.HELD)
    stepper = SpatialStepper(config, yaw, pitch)
    rows = [stepper.state]
    forces = []
    while stepper.status == 0 and stepper.step_index < config.step_count:
        answer = spatial_wall_loads(stepper.model, stepper.state)
        forces.append((answer.lateral_force_n, answer.vertical_force_n, answer.drag_force_n,
                       answer.yaw_moment_n_m))
        stepper.step(answer.lateral_force_n, answer.vertical_force_n, answer.drag_force_n,
                     answer.yaw_moment_n_m, answer.stiffness_n_per_m)
        rows.append(stepper.state)
    got = np.array([[float(np.real(v)) for v in row] for row in rows])
    for k, name in enumerate(("swing_angle_rad", "swing_rate_rad_s", "pitch_angle_rad",
                              "pitch_rate_rad_s", "yaw_angle_rad", "yaw_rate_rad_s")):
        assert np.array_equal(got[:, k], getattr(offline, name))
    held = np.array(forces)
    assert np.array_equal(held[:, 0], offline.lateral_force_n[:-1])
    assert np.array_equal(held[:, 2], offline.drag_force_n[:-1])
    assert np.array_equal(held[:, 3], offline.yaw_moment_n_m[:-1])
    assert stepper.status == offline.status


def test_wall_loads_pitch_moment_and_stiffness(preset: ExperimentConfig) -> None:
    config = preset.replace(wall_model="images")
    model = SpatialModel(config, YawConfig(), FREE)
    state = model.initial_state()._replace(pitch_angle_rad=0.1, yaw_angle_rad=0.2)
    answer = spatial_wall_loads(model, state)
    phi, theta, ell = 0.5235987755982988, 0.1, model.length_m
    expected = ell * (answer.drag_force_n * math.cos(theta)
                      - answer.lateral_force_n * math.sin(theta) * math.sin(phi)
                      + answer.vertical_force_n * math.sin(theta) * math.cos(phi))
    assert answer.pitch_moment_n_m == pytest.approx(expected, rel=1e-14)
    # dF/dc by a central difference in phi (pitch held), c = l cos(theta) sin(phi).
    h = 1e-6
    f = [spatial_wall_loads(model, state._replace(swing_angle_rad=phi + s)).lateral_force_n
         for s in (h, -h)]
    dc = ell * math.cos(theta) * (math.sin(phi + h) - math.sin(phi - h))
    assert answer.stiffness_n_per_m == pytest.approx((f[0] - f[1]) / dc, rel=1e-6)
    assert len(answer.image_positions_m) == 2


def test_stepper_stops_on_bad_loads_and_refuses_locked_pitch(preset: ExperimentConfig) -> None:
    with pytest.raises(ValueError, match="free pitch"):
        SpatialStepper(preset, YawConfig(), PitchConfig())
    stepper = SpatialStepper(preset, YawConfig(), FREE)
    outcome = stepper.step(0.0, math.nan)
    assert outcome.status == 2 and "vertical_force_n=nan" in outcome.message
    assert stepper.step(0.0).status == 2


def test_parameters_round_trip_and_errors() -> None:
    defaults = pitch_config_from_parameters({})
    assert defaults == PitchConfig() and defaults.locked
    free = pitch_config_from_parameters({"pitch_mode": "free", "initial_pitch_rad": 0.1})
    assert pitch_config_from_parameters(pitch_parameters(free)) == free
    assert list(pitch_parameters(free)) == list(PITCH_PARAMETERS)
    for values, match in (({"pitch": 1.0}, "unknown pitch parameter"),
                          ({"pitch_mode": "loose"}, "pitch_mode='loose'"),
                          ({"drag_coefficient": -1.0}, "drag_coefficient=-1.0 must be >= 0"),
                          ({"drag_coefficient": "a"}, "drag_coefficient='a'"),
                          ({"pitch_mode": "free", "initial_pitch_rad": 2.0}, "(-pi/2, pi/2)"),
                          ({"initial_pitch_rate_rad_s": math.inf}, "must be a finite"),
                          ({"initial_pitch_rad": 0.1}, "pitch_mode=locked holds theta = 0")):
        with pytest.raises(SlungSimError, match=match.replace("(", r"\(").replace(")", r"\)")):
            pitch_config_from_parameters(values)


def test_modes_at_zero_speed_are_the_pendulum_closed_forms(preset: ExperimentConfig) -> None:
    """Hanging at rest: roll sqrt(m g l / I_P), pitch sqrt(m g l / (m l^2 + B)) with
    B = I_P - m l^2 + m (L^2 - w^2)/12, yaw sqrt(k / I_z)."""
    stiffness = 0.02
    yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=stiffness)
    table = spatial_modes(preset.replace(wall_model="none"), yaw, FREE, [0.0], ("narrow",))
    m, ell, g = preset.mass_kg, preset.centre_distance_m, preset.gravity_m_s2
    roll_inertia = preset.resolved_inertia_about_pivot_kg_m2
    pitch_inertia = roll_inertia + m * (preset.box_length_m ** 2 - preset.box_width_m ** 2) / 12
    yaw_inertia = m * (preset.box_length_m ** 2 + preset.box_width_m ** 2) / 12
    expected = sorted([math.sqrt(m * g * ell / roll_inertia),
                       math.sqrt(m * g * ell / pitch_inertia),
                       math.sqrt(stiffness / yaw_inertia)])
    values = table.eigenvalues[0, 0]
    assert np.max(np.abs(values.real)) < 1e-9
    got = sorted(v.imag for v in values if v.imag > 0)
    assert got == pytest.approx(expected, rel=1e-12)
    assert table.pitch_angle_rad[0, 0] == 0.0


def test_modes_follow_the_trailing_equilibrium(preset: ExperimentConfig) -> None:
    from slung_sim.physics.spatial.equilibrium import trailing_pitch_rad
    speeds = [3.0, 6.7056]
    table = spatial_modes(preset, YawConfig(), FREE, speeds)
    for j, speed in enumerate(speeds):
        theta = trailing_pitch_rad(preset.replace(freestream_speed_m_s=speed), YawConfig(), FREE)
        assert table.pitch_angle_rad[0, j] == pytest.approx(theta, abs=1e-12)
        assert abs(table.yaw_angle_rad[1, j] - 0.5 * math.pi) < 1e-9
    assert np.all(np.isfinite(table.growth_rate_per_s))
