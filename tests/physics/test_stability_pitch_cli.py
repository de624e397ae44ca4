"""slung-stability --pitch free: the 6-state table, JSON, plots, the checks against known
values, --pitch locked unchanged, and one-line errors."""
import json
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.presets import load_preset
from slung_sim.physics.spatial.dynamics import SpatialModel
from slung_sim.physics.spatial.equilibrium import trailing_pitch_rad
from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode
from slung_sim.physics.yaw.dynamics import YawConfig
from slung_sim.tools.stability import cli as stability_cli


def _json(capsys, args):
    assert stability_cli.main([*args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _branch(data, case, name):
    return next(b for b in data["cases"][case]["branches"] if b["name"] == name)


def test_table_and_plots_with_pitch_free(tmp_path, capsys):
    assert stability_cli.main(["--pitch", "free", "--speeds", "0:12:13", "--sling-stiffness",
                               "0.05", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "pitch free (C_D 1.05)" in printed
    assert "static divergence (6-state)" in printed and "free air" in printed
    assert "trail [deg]" in printed and "pitch f [rad/s]" in printed
    assert "(the preset's speed)" in printed and "theta =" in printed
    for kind in ("root_locus", "growth_rate", "pitch"):
        assert (tmp_path / f"conex_42in_{kind}.png").stat().st_size > 0


def test_known_values(tmp_path, capsys):
    """The narrow branch's yaw divergence is the planar one (the strip's loads do not
    depend on the pitch), the trailing angle is atan(D / W), and with no stream the pitch
    mode is the pendulum's along the stream, undamped; drag damps it."""
    args = ["--speeds", "0:8:9", "--sling-stiffness", "0.05", "--out", str(tmp_path)]
    planar = _json(capsys, args)
    spatial = _json(capsys, [*args, "--pitch", "free", "--drag-coefficient", "0.9"])
    assert spatial["pitch"] == "free" and spatial["drag_coefficient"] == 0.9
    for case in (0, 1):
        expected = _branch(planar, case, "narrow")["static_divergence"]["speed_m_s"]
        found = _branch(spatial, case, "narrow")["static_divergence"]["speed_m_s"]
        assert found == pytest.approx(expected, rel=1e-8)
    config = load_preset("conex_42in").replace(forcing="none", wall_model="none")
    yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=0.05)
    pitch = PitchConfig(mode=PitchMode.FREE, drag_coefficient=0.9)
    narrow = _branch(spatial, 1, "narrow")
    assert len(narrow["points"]) == 9
    for point in narrow["points"]:
        speed = point["speed_m_s"]
        assert len(point["eigenvalues"]) == 6
        assert point["pitch_angle_rad"] == pytest.approx(
            trailing_pitch_rad(config.replace(freestream_speed_m_s=speed), yaw, pitch),
            rel=1e-10, abs=1e-14)
        if speed > 0.0:
            assert point["pitch_mode"]["growth_rate_per_s"] < 0.0
    model = SpatialModel(config.replace(freestream_speed_m_s=0.0), yaw, pitch)
    omega = math.sqrt(model.gravity_moment_n_m / (model.point_inertia_kg_m2 + model.inertia_b))
    still = narrow["points"][0]["pitch_mode"]
    assert still["dominant"] == "pitch"
    assert still["frequency_rad_s"] == pytest.approx(omega, rel=1e-9)
    assert abs(still["growth_rate_per_s"]) < 1e-9


def test_pitch_locked_is_todays_output(tmp_path, capsys):
    args = ["--speeds", "0:10:11", "--sling-stiffness", "0.05", "--out", str(tmp_path)]
    assert stability_cli.main(args) == 0
    default = capsys.readouterr().out
    assert stability_cli.main([*args, "--pitch", "locked"]) == 0
    assert capsys.readouterr().out == default
    assert "static yaw divergence" in default and "trail [deg]" not in default
    assert not (tmp_path / "conex_42in_pitch.png").exists()


def test_a_swivel_diverges_at_any_speed_with_pitch_free(tmp_path, capsys):
    data = _json(capsys, ["--pitch", "free", "--speeds", "0:6:7", "--out", str(tmp_path)])
    narrow = _branch(data, 0, "narrow")
    assert narrow["static_divergence"]["speed_m_s"] == 0.0
    assert narrow["static_divergence"]["note"] == "no yaw stiffness: divergent at any speed"
    assert data["speeds_m_s"] == pytest.approx(list(np.linspace(0, 6, 7)))


def _closed_or_skip(monkeypatch):
    """Use helper "closed"'s factory (from its section_model until its __init__ exports
    it); skip when the closed section cannot be built yet."""
    try:
        import slung_sim.physics.walls.closed as closed
        if not hasattr(closed, "make_closed_section"):
            from slung_sim.physics.walls.closed.section_model import make_closed_section
            monkeypatch.setattr(closed, "make_closed_section", make_closed_section,
                                raising=False)
        from slung_sim.physics.spatial.walls import make_spatial_walls
        make_spatial_walls(load_preset("conex_42in").replace(wall_model="closed",
                                                             forcing="none"), YawConfig())
    except (ImportError, AttributeError, SlungSimError) as error:
        pytest.skip(f"wall_model closed not available yet: {error}")


def test_closed_section_with_pitch_free(tmp_path, capsys, monkeypatch):
    _closed_or_skip(monkeypatch)
    assert stability_cli.main(["--pitch", "free", "--wall-model", "closed", "--speeds",
                               "0:8:5", "--sling-stiffness", "0.05", "--out",
                               str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "the closed section in 3-D" in printed
    assert "conex_42in (1.0668 x 1.0668 m)" in printed


@pytest.mark.parametrize("args,message", [
    (["--drag-coefficient", "0.9"], "--drag-coefficient is the pitch's drag"),
    (["--wall-model", "closed"], "--wall-model closed needs --pitch free"),
    (["--pitch", "free", "--drag-coefficient", "-1"], "drag_coefficient=-1.0 must be >= 0"),
    (["--pitch", "sideways"], "invalid choice: 'sideways'"),
    (["--pitch", "free", "--speeds", "5:1:10"], "--speeds '5:1:10' needs 0 <= A < B"),
])
def test_bad_input_is_one_line_and_status_2(tmp_path, capsys, args, message):
    assert stability_cli.main([*args, "--speeds", "0:2:3", "--out", str(tmp_path)]
                              if "--speeds" not in args else [*args, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
