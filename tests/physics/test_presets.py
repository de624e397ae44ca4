"""Presets, ROS 2 parameter files, validation and Froude scaling."""
import math
import os

import pytest
import yaml

from slung_sim.errors import SlungSimError
from slung_sim.physics import presets
from slung_sim.physics.presets import (
    ExperimentConfig,
    FroudeScaling,
    load_parameter_file,
    load_preset,
    preset_path,
)

PRESETS = {"conex_42in": presets.TUNNEL_42_INCH, "conex_harper_7x9": presets.TUNNEL_HARPER_7X9}
STRINGS = {"wall_model", "forcing"}


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_files_are_ros2_parameter_files_with_typed_floats(name):
    document = yaml.safe_load(preset_path(name).read_text())
    assert list(document) == ["/**"] and list(document["/**"]) == ["ros__parameters"]
    params = document["/**"]["ros__parameters"]
    assert set(params) == set(presets.PARAMETER_NAMES)
    for key, value in params.items():
        # ROS 2 refuses an integer YAML value for a declared double parameter.
        assert isinstance(value, str if key in STRINGS else float), key


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_files_hold_the_python_presets(name):
    assert load_parameter_file(preset_path(name)) == presets.preset_parameters(PRESETS[name])


def test_42_inch_preset_swings_at_the_papers_4_51_rad_s(base):
    assert base.small_angle_frequency_rad_s == pytest.approx(
        presets.PAPER_SIMULATED_FREQUENCY_RAD_S, rel=1e-9)
    assert base.tunnel_width_m == pytest.approx(42 * presets.INCH_M, rel=1e-15)


def test_harper_preset_geometry(harper, base):
    assert (harper.tunnel_width_m, harper.tunnel_height_m) == (2.7432, 2.1336)
    assert harper.sling_length_m == base.sling_length_m


def test_conex_model_is_froude_scaled_full_scale():
    box = presets.conex_model_box()
    assert box["box_length_m"] == pytest.approx(8 * 0.3048 / 11, rel=1e-15)
    assert box["box_width_m"] == pytest.approx(6 * 0.3048 / 11, rel=1e-15)
    assert box["box_height_m"] == pytest.approx(6 * 0.3048 / 11, rel=1e-15)
    assert box["mass_kg"] == pytest.approx(4352 * 0.45359237 / 11 ** 3, rel=1e-15)


@pytest.mark.parametrize("quantity,exponent", [("length", 1), ("mass", 3), ("frequency", -0.5),
                                               ("velocity", 0.5), ("time", 0.5)])
def test_froude_scaling_exponents_and_round_trip(quantity, exponent):
    scaling = FroudeScaling(11.0)
    assert scaling.to_model(7.0, quantity) == pytest.approx(7.0 / 11.0 ** exponent, rel=1e-15)
    assert scaling.to_full(scaling.to_model(7.0, quantity), quantity) == pytest.approx(7.0)


def test_froude_scaled_pendulum_frequency_scales_as_one_over_root_n(base):
    """Build the full-scale load from the model and compare frequencies: omega ~ 1/sqrt(n)."""
    scaling = FroudeScaling(11.0)
    full = base.replace(**{k: scaling.to_full(getattr(base, k), "length")
                           for k in ("box_length_m", "box_width_m", "box_height_m",
                                     "sling_length_m", "tunnel_width_m", "tunnel_height_m")},
                        mass_kg=scaling.to_full(base.mass_kg, "mass"))
    assert scaling.to_model(full.small_angle_frequency_rad_s, "frequency") == pytest.approx(
        base.small_angle_frequency_rad_s, rel=1e-12)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, True, "11"])
def test_froude_scaling_rejects_bad_factors(bad):
    with pytest.raises(SlungSimError, match="scale_factor"):
        FroudeScaling(bad)
    with pytest.raises(SlungSimError, match="quantity"):
        FroudeScaling(11.0).to_model(1.0, "charge")


def test_defaults_round_trip_and_replace():
    config = ExperimentConfig.from_parameters({})
    assert ExperimentConfig.from_parameters(config.to_parameters()) == config
    assert config == load_preset("conex_42in")
    changed = config.replace(tunnel_width_m=2.0)
    assert changed.tunnel_width_m == 2.0 and changed.box_width_m == config.box_width_m
    assert config.flatness == pytest.approx(1.0)
    assert config.resolved_equivalent_radius_m == pytest.approx(
        math.sqrt(config.box_length_m * config.box_width_m / math.pi))
    point_mass_inertia = config.mass_kg * config.centre_distance_m ** 2
    assert config.resolved_inertia_about_pivot_kg_m2 > point_mass_inertia


@pytest.mark.parametrize("params,message", [
    ({"sling_length_m": -0.3}, r"sling_length_m=-0.3 must be > 0"),
    ({"box_length_m": -0.1}, r"box_length_m=-0.1 must be > 0"),
    ({"mass_kg": -1.0}, r"mass_kg=-1.0 must be > 0"),
    ({"mass_kg": 0}, r"mass_kg=0.0 must be > 0"),
    ({"box_width_m": 1.2}, r"box_width_m=1.2 does not fit in tunnel_width_m=1.0668"),
    ({"initial_angle_rad": 1.3}, r"initial_angle_rad=1.3 puts the box in the wall"),
    ({"initial_angle_rad": -1.3}, r"initial_angle_rad=-1.3 puts the box in the wall"),
    ({"initial_angle_rad": 2.0}, r"initial_angle_rad=2.0 must be within"),
    ({"tunnel_width_m": math.nan}, r"tunnel_width_m=nan must be finite"),
    ({"dt_s": True}, r"dt_s=True must be a number"),
    ({"dt_s": "0.001"}, r"dt_s='0.001' must be a number"),
    ({"duration_s": 0.0001}, r"duration_s=0.0001 is shorter than dt_s"),
    ({"damping_n_m_s_per_rad": -0.1}, r"damping_n_m_s_per_rad=-0.1 must be >= 0"),
    ({"inertia_about_pivot_kg_m2": 0.01}, r"inertia_about_pivot_kg_m2=0.01 is below m l\^2"),
    ({"box_height_m": 3.0, "tunnel_height_m": 2.0}, r"box_height_m=3.0 does not fit"),
    ({"wall_model": "mirrors"}, r"wall_model='mirrors' is not one of"),
    ({"wall_model": "images-5"}, r"wall_model='images-5': N must be an even"),
    ({"forcing": "yaw"}, r"forcing='yaw' is not one of none\|sine\|wall_derivative"),
    ({"forcing": 3}, r"forcing=3 must be a string"),
    ({"tunnel_widht_m": 1.0}, r"unknown parameter\(s\) \['tunnel_widht_m'\]"),
])
def test_bad_parameters_raise_a_specific_slung_sim_error(params, message):
    with pytest.raises(SlungSimError, match=message) as caught:
        ExperimentConfig.from_parameters(params)
    assert isinstance(caught.value, ValueError)


def test_parameter_file_errors(tmp_path):
    with pytest.raises(SlungSimError, match="cannot be read"):
        load_parameter_file(tmp_path / "missing.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("/**: [unclosed\n")
    with pytest.raises(SlungSimError, match="not valid YAML"):
        load_parameter_file(broken)
    flat = tmp_path / "flat.yaml"
    flat.write_text("tunnel_width_m: 1.0\n")
    with pytest.raises(SlungSimError, match="no 'ros__parameters'"):
        load_parameter_file(flat)
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("/**:\n  ros__parameters:\n    speed: 3.0\n")
    with pytest.raises(SlungSimError, match=r"unknown parameter\(s\) \['speed'\]"):
        load_parameter_file(unknown)


def test_parameter_files_merge_node_sections_and_round_trip(tmp_path):
    path = tmp_path / "two.yaml"
    path.write_text("/**:\n  ros__parameters:\n    tunnel_width_m: 1.5\n    dt_s: 0.002\n"
                    "/simulator:\n  ros__parameters:\n    dt_s: 0.0005\n")
    assert load_parameter_file(path) == {"tunnel_width_m": 1.5, "dt_s": 0.0005}
    written = tmp_path / "written.yaml"
    config = ExperimentConfig.from_parameters({"wall_model": "images-8", "dt_s": 0.002})
    written.write_text(presets.format_parameter_file(config.to_parameters(), "a header"))
    assert load_preset(written) == config


def test_preset_path_finds_the_source_tree_and_an_installed_share_dir(tmp_path, monkeypatch):
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert preset_path("conex_42in").parent.name == "config"
    prefix = tmp_path / "install" / "slung_sim"
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "slung_sim").touch()
    (prefix / "share" / "slung_sim" / "config").mkdir(parents=True)
    installed = prefix / "share" / "slung_sim" / "config" / "only_installed.yaml"
    installed.write_text("/**:\n  ros__parameters:\n    tunnel_width_m: 1.7\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix) + os.pathsep + "/nonexistent")
    assert preset_path("only_installed") == installed
    assert load_preset("only_installed").tunnel_width_m == 1.7


def test_unknown_preset_lists_what_exists():
    with pytest.raises(SlungSimError, match=r"preset 'conex_99in' not found.*conex_42in"):
        preset_path("conex_99in")
    with pytest.raises(SlungSimError, match="bare file stem"):
        preset_path("../etc/passwd")
