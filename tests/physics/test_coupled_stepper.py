"""The graph's yaw pieces without ROS: the stepper, wall_aero's loads and the parameters."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.pendulum.integrate import PendulumStepper, StepStatus
from slung_sim.physics.yaw.airload_map import AirloadMap, format_airload_map
from slung_sim.physics.yaw.dynamics import CoupledModel, Scheme, State, YawConfig, simulate_coupled
from slung_sim.physics.yaw.parameters import (
    YAW_PARAMETER_NAMES,
    yaw_config_from_parameters,
    yaw_parameters,
)
from slung_sim.physics.yaw.stepper import CoupledStepper, coupled_wall_loads

YAW_DEG = np.arange(-180.0, 180.0, 7.5)
BETA = np.radians(YAW_DEG)


def _columns() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (0.4 * np.sin(2 * BETA), -0.2 * np.sin(2 * BETA), 1.0 + 0.3 * np.cos(2 * BETA))


def _map() -> AirloadMap:
    return AirloadMap(YAW_DEG, *_columns(), 0.03, 0.2)


def _stepped_run(config, yaw: YawConfig) -> CoupledStepper:
    """What the lockstep graph does: wall_aero's loads at each published state, held."""
    stepper = CoupledStepper(config, yaw)
    for _ in range(config.step_count):
        loads = coupled_wall_loads(stepper.model, stepper.state)
        if stepper.step(loads.lateral_force_n, loads.stiffness_n_per_m,
                        loads.yaw_moment_n_m).status is not StepStatus.OK:
            break
    return stepper


@pytest.mark.parametrize("walls", ["images", "none"])
@pytest.mark.parametrize("with_map", [False, True])
def test_stepping_with_wall_aeros_loads_is_the_offline_held_run_bit_for_bit(base, walls,
                                                                            with_map):
    config = base.replace(forcing="none", wall_model=walls, duration_s=2.0,
                          initial_angle_rad=0.3)
    yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=0.05, initial_yaw_rad=0.25,
                    initial_yaw_rate_rad_s=0.1, airload_map=_map() if with_map else None)
    offline = simulate_coupled(config, yaw, Scheme.HELD)
    stepper = _stepped_run(config, yaw)
    assert stepper.step_index == offline.time_s.size - 1
    final = (offline.swing_angle_rad[-1], offline.swing_rate_rad_s[-1],
             offline.yaw_angle_rad[-1], offline.yaw_rate_rad_s[-1])
    assert tuple(float(v) for v in stepper.state) == tuple(float(v) for v in final)
    assert stepper.yaw_angle_rad != 0.0


def test_wall_contact_stops_the_stepper_as_the_offline_run(base):
    # A 0.6 rad swing in a 0.8 m tunnel: a corner reaches a wall within a swing.
    config = base.replace(forcing="none", wall_model="images", duration_s=5.0,
                          initial_angle_rad=0.6, tunnel_width_m=0.8)
    yaw = YawConfig(initial_yaw_rad=0.3)
    offline = simulate_coupled(config, yaw, Scheme.HELD)
    assert offline.status is StepStatus.WALL_CONTACT
    stepper = _stepped_run(config, yaw)
    assert stepper.status is StepStatus.WALL_CONTACT
    assert stepper.message == offline.message
    assert stepper.swing_angle_rad == offline.swing_angle_rad[-1]
    # A stopped stepper keeps its last outcome.
    assert stepper.step(0.0).status is StepStatus.WALL_CONTACT


def test_non_finite_loads_blow_the_run_up_without_raising(base):
    stepper = CoupledStepper(base.replace(forcing="none"), YawConfig())
    outcome = stepper.step(0.0, 0.0, math.nan)
    assert outcome.status is StepStatus.BLEW_UP and "yaw_moment_n_m=nan" in outcome.message
    assert stepper.step_index == 0


def test_the_loads_wall_aero_sends(base):
    config = base.replace(forcing="none", wall_model="images")
    model = CoupledModel(config, YawConfig(airload_map=_map()))
    state = State(0.3, 0.4, 0.5, -0.2)
    loads = coupled_wall_loads(model, state)
    aero = model.aero(state)
    assert loads.lateral_force_n == float(np.real(aero.lateral_force_n))
    assert loads.yaw_moment_n_m == float(np.real(aero.yaw_moment_n_m))
    # The side force is the map's part: the potential-flow model without a map gives
    # the rest.
    potential = CoupledModel(config, YawConfig()).aero(state)
    assert loads.airload_side_force_n == pytest.approx(
        loads.lateral_force_n - float(np.real(potential.lateral_force_n)), rel=1e-12)
    assert coupled_wall_loads(CoupledModel(config, YawConfig()), state) \
        .airload_side_force_n == 0.0
    # dF/dy by complex step equals a central difference of the force along y.
    step = 1e-6

    def force_at(angle: float) -> float:
        return float(np.real(model.aero(state._replace(swing_angle_rad=angle))
                             .lateral_force_n))
    central = (force_at(0.3 + step) - force_at(0.3 - step)) / (2 * step)
    assert loads.stiffness_n_per_m == pytest.approx(
        central / (model.length_m * math.cos(0.3)), rel=1e-7)
    # The images are the mirrors of the centre in the walls at +-W/2.
    offset = model.length_m * math.sin(0.3)
    width = config.tunnel_width_m
    assert loads.image_positions_m == (-width - offset, width - offset)
    free_air = CoupledModel(config.replace(wall_model="none"), YawConfig())
    assert coupled_wall_loads(free_air, state).image_positions_m == ()


def test_a_locked_pendulum_stepper_reports_yaw_zero(base):
    stepper = PendulumStepper(base)
    assert (stepper.yaw_angle_rad, stepper.yaw_rate_rad_s) == (0.0, 0.0)
    with pytest.raises(ValueError, match="PendulumStepper"):
        CoupledStepper(base, YawConfig(locked=True))


def test_yaw_parameters_round_trip_and_default_to_locked(tmp_path):
    assert yaw_config_from_parameters({}) == YawConfig(locked=True)
    yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=0.1, yaw_damping_n_m_s_per_rad=0.01,
                    section="ellipse", initial_yaw_rad=0.2, initial_yaw_rate_rad_s=-0.1)
    values = yaw_parameters(yaw)
    assert tuple(values) == YAW_PARAMETER_NAMES
    assert yaw_config_from_parameters(values) == yaw
    path = tmp_path / "map.csv"
    path.write_text(format_airload_map(YAW_DEG, *_columns(), 0.03, 0.2, comment="test"))
    loaded = yaw_config_from_parameters({"yaw_mode": "free", "airload_map_file": "map.csv"},
                                        base_directory=tmp_path)
    assert loaded.airload_map is not None
    assert loaded.airload_map.reference_area_m2 == 0.03


@pytest.mark.parametrize("values, match", [
    ({"yaw_mode": "loose"}, r"yaw_mode='loose' must be one of \['locked', 'free'\]"),
    ({"yaw_section": "square"}, "yaw_section='square'"),
    ({"yaw_inertia_kg_m2": "heavy"}, "yaw_inertia_kg_m2='heavy' must be a finite number"),
    ({"yaw_mode": "free", "yaw_damping_n_m_s_per_rad": -1.0},
     "yaw_damping_n_m_s_per_rad=-1.0 must be a finite number >= 0"),
    ({"initial_yaw_rad": 0.1}, "yaw_mode=locked holds psi = 0, but initial_yaw_rad"),
    ({"yaw_mode": "free", "four_leg_bottom_radius_m": 0.1},
     "a four-leg sling needs both > 0"),
    ({"yaw_mode": "free", "four_leg_bottom_radius_m": 0.1, "four_leg_height_m": 0.2,
      "sling_yaw_stiffness_n_m_per_rad": 0.1}, "not both"),
    ({"yaw_mode": "free", "airload_map_file": "/nonexistent/map.csv"}, "cannot read it"),
    ({"yaw_angle": 0.1}, r"unknown yaw parameter\(s\) \['yaw_angle'\]"),
])
def test_bad_yaw_parameters_are_refused_with_their_reason(values, match):
    with pytest.raises(SlungSimError, match=match):
        yaw_config_from_parameters(values)
