"""Airload maps: the CSV, periodic interpolation, the box's symmetries, parsing errors."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.yaw.airload_map import (
    AirloadMap,
    format_airload_map,
    load_airload_map,
)
from slung_sim.physics.yaw.dynamics import CoupledModel, State, YawConfig

YAW = np.arange(-180.0, 180.0, 7.5)
BETA = np.radians(YAW)


def _columns():
    return (0.4 * np.sin(2 * BETA) + 0.1 * np.sin(4 * BETA), -0.2 * np.sin(2 * BETA),
            1.0 + 0.3 * np.cos(2 * BETA))


def _write(tmp_path, text, name="map.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_round_trip_and_periodic_spline_interpolation(tmp_path):
    side, moment, drag = _columns()
    path = _write(tmp_path, format_airload_map(YAW, side, moment, drag, 0.0276, 0.2217,
                                               comment="synthetic, for tests"))
    airload = load_airload_map(path)
    assert airload.reference_area_m2 == 0.0276 and airload.reference_length_m == 0.2217
    for angle, value in zip(BETA, side):
        assert complex(airload.coefficients(angle).side).real == pytest.approx(value, abs=1e-14)
    # Periodic: a turn later is the same, and between nodes the spline follows the
    # smooth functions closely (7.5 deg spacing, cubic: error ~ h^4).
    for angle in np.radians([-179.0, -33.3, 0.1, 91.0, 179.9]):
        here = airload.coefficients(angle)
        later = airload.coefficients(angle + 2 * math.pi)
        assert complex(here.drag) == pytest.approx(complex(later.drag), abs=1e-13)
        exact = 0.4 * math.sin(2 * angle) + 0.1 * math.sin(4 * angle)
        assert complex(here.side).real == pytest.approx(exact, abs=2e-4)
    # Complex-step derivative of the spline equals the smooth derivative closely.
    slope = np.imag(airload.coefficients(0.2 + 1e-30j).yaw_moment) / 1e-30
    assert slope == pytest.approx(-0.4 * math.cos(0.4), abs=2e-3)


@pytest.mark.parametrize("change,match", [
    ("side_even", "C_Y.*must be odd in yaw"),
    ("moment_offset", "C_N.*must be odd in yaw"),
    ("drag_period", "C_D.*must repeat every 180 deg"),
])
def test_broken_box_symmetries_are_refused_with_the_angle_and_values(change, match):
    side, moment, drag = _columns()
    if change == "side_even":
        side = side + 0.2 * np.cos(2 * BETA)
    elif change == "moment_offset":
        moment = moment + 0.05
    else:
        drag = drag + 0.3 * np.cos(BETA)
    with pytest.raises(SlungSimError, match=match):
        AirloadMap(YAW, side, moment, drag, 0.03, 0.2)


@pytest.mark.parametrize("text,match", [
    ("yaw_deg,C_Y,C_N,C_D\n0,0,0,1\n", "missing metadata line"),
    ("# reference_area_m2: 0.03\n# reference_length_m: x\nyaw_deg,C_Y,C_N,C_D\n",
     "reference_length_m='x' is not a number"),
    ("# reference_area_m2: 0.03\n# reference_length_m: 0.2\nyaw,CY,CN,CD\n0,0,0,1\n",
     "header 'yaw,CY,CN,CD'"),
    ("# reference_area_m2: 0.03\n# reference_length_m: 0.2\nyaw_deg,C_Y,C_N,C_D\n0,0,0\n",
     "line 4: 3 values"),
    ("# reference_area_m2: 0.03\n# reference_length_m: 0.2\nyaw_deg,C_Y,C_N,C_D\n0,0,a,1\n",
     "line 4: C_N='a' is not a number"),
    ("# reference_area_m2: 0.03\n# reference_length_m: 0.2\nyaw_deg,C_Y,C_N,C_D\n0,nan,0,1\n",
     "line 4: C_Y='nan' must be finite"),
    ("# reference_area_m2: 0.03\n# reference_length_m: 0.2\nyaw_deg,C_Y,C_N,C_D\n",
     "no data rows"),
    ("# reference_area_m2: -1\n# reference_length_m: 0.2\nyaw_deg,C_Y,C_N,C_D\n"
     + "".join(f"{a},0,0,1\n" for a in range(0, 360, 30)), "reference_area_m2=-1.0"),
    ("# reference_area_m2: 0.03\n# reference_length_m: 0.2\nyaw_deg,C_Y,C_N,C_D\n"
     + "".join(f"{a},0,0,1\n" for a in range(0, 180, 20)), "gap"),
    ("# reference_area_m2: 0.03\n# reference_length_m: 0.2\nyaw_deg,C_Y,C_N,C_D\n"
     + "".join(f"{a},0,0,1\n" for a in (0, 30, 30, 60, 90, 120, 150, 180, 210)),
     "must increase strictly; row 3"),
    ("# reference_area_m2: 0.03\n# reference_length_m: 0.2\nyaw_deg,C_Y,C_N,C_D\n"
     + "".join(f"{a},0,0,1\n" for a in range(0, 361, 30)), "spans 360"),
])
def test_parsing_errors_name_the_file_line_and_value(tmp_path, text, match):
    path = _write(tmp_path, text)
    with pytest.raises(SlungSimError, match=match) as caught:
        load_airload_map(path)
    assert str(path) in str(caught.value)


def test_missing_file_is_one_clear_error(tmp_path):
    with pytest.raises(SlungSimError, match="cannot read it"):
        load_airload_map(tmp_path / "absent.csv")


def test_sideslip_includes_the_swing_velocity(base):
    """A map with only drag pushes against the swing: -q S C_D (dy/dt) / V."""
    drag_only = AirloadMap(YAW, 0 * BETA, 0 * BETA, 1.2 + 0 * BETA, 0.03, 0.2)
    config = base.replace(wall_model="none")
    model = CoupledModel(config, YawConfig(airload_map=drag_only))
    rate = 0.8
    loads = model.aero(State(0.0, rate, 0.0, 0.0))
    swing = model.length_m * rate
    speed_sq = config.freestream_speed_m_s ** 2 + swing ** 2
    expected = -0.5 * config.air_density_kg_m3 * speed_sq * 0.03 * 1.2 * swing / math.sqrt(
        speed_sq)
    assert complex(loads.lateral_force_n).real == pytest.approx(expected, rel=1e-12)
    # A side-force map at rest and yawed: the side force is q S C_Y(psi).
    side, moment, drag = _columns()
    model = CoupledModel(config, YawConfig(airload_map=AirloadMap(YAW, side, moment, drag,
                                                                  0.03, 0.2)))
    yawed = model.aero(State(0.0, 0.0, math.radians(30.0), 0.0))
    q = 0.5 * config.air_density_kg_m3 * config.freestream_speed_m_s ** 2
    exact_side = 0.4 * math.sin(math.radians(60)) + 0.1 * math.sin(math.radians(120))
    assert complex(yawed.lateral_force_n).real == pytest.approx(q * 0.03 * exact_side,
                                                                rel=1e-3)
