"""Free yaw, pitch locked, in the closed section: the 3-D box's loads at rest height."""
import math

import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.presets import load_preset
from slung_sim.physics.walls.closed import make_closed_section
from slung_sim.physics.yaw.airload_map import AirloadMap
from slung_sim.physics.yaw.dynamics import (
    CoupledModel,
    FourLegSling,
    State,
    YawConfig,
    simulate_coupled,
)


@pytest.fixture(scope="module")
def closed_config():
    return load_preset("conex_42in").replace(wall_model="closed", forcing="none",
                                             duration_s=2.0, initial_angle_rad=0.3)


YAW = YawConfig(four_leg_sling=FourLegSling(0.02, 0.05, 0.25), initial_yaw_rad=0.1)


def test_the_loads_are_the_closed_sections_at_rest_height(closed_config):
    model = CoupledModel(closed_config, YAW)
    state = State(0.3, 0.0, 0.1, 0.0)
    expected = make_closed_section(closed_config, YAW).loads(
        model.length_m * math.sin(0.3), 0.0, 0.1)
    loads = model.aero(state)
    assert loads.lateral_force_n == expected.lateral_force_n
    assert loads.yaw_moment_n_m == expected.yaw_moment_n_m


def test_the_roll_moment_derives_from_the_potential(closed_config):
    model = CoupledModel(closed_config, YAW)
    step = 1e-30
    slope = model.aero(State(0.3 + 1j * step, 0.0, 0.1, 0.0)).potential_j.imag / step
    force = model.aero(State(0.3, 0.0, 0.1, 0.0)).lateral_force_n.real
    assert slope == pytest.approx(-force * model.length_m * math.cos(0.3), rel=1e-12)


def test_energy_is_kept_without_damping(closed_config):
    run = simulate_coupled(closed_config, YAW)
    model = CoupledModel(closed_config, YAW)
    first, last = (State(run.swing_angle_rad[i], run.swing_rate_rad_s[i],
                         run.yaw_angle_rad[i], run.yaw_rate_rad_s[i]) for i in (0, -1))
    assert abs((model.energy_j(last) - model.energy_j(first)) / model.energy_j(first)) < 1e-9


def test_an_airload_map_with_closed_and_pitch_locked_is_refused(closed_config):
    airload = AirloadMap.__new__(AirloadMap)
    model = CoupledModel(closed_config, YawConfig(airload_map=airload))
    with pytest.raises(SlungSimError, match="closed with an airload map needs pitch_mode"):
        model.aero(State(0.1, 0.0, 0.0, 0.0))


def test_the_trailing_angle_in_the_closed_section_balances_the_pitch_moment():
    from slung_sim.physics.spatial.dynamics import SpatialModel, SpatialState
    from slung_sim.physics.spatial.equilibrium import trailing_pitch_of
    from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode
    config = load_preset("conex_42in").replace(wall_model="closed", forcing="none",
                                               freestream_speed_m_s=20.0)
    model = SpatialModel(config, YawConfig(), PitchConfig(mode=PitchMode.FREE))
    theta = trailing_pitch_of(model)
    loads = model.loads(SpatialState(0.0, 0.0, theta, 0.0, 0.0, 0.0))
    # Q_theta / l of the drag, the vertical force and the weight vanishes there.
    residual = (loads.drag_force_n * math.cos(theta)
                + (loads.vertical_force_n - model.weight_n) * math.sin(theta)).real
    assert abs(residual) < 1e-12 * model.weight_n
    assert 0.0 < theta < 0.5 * math.pi
