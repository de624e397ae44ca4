"""slung-stability end to end: the table, JSON, plots and one-line errors."""
import json

import numpy as np
import pytest

from slung_sim.physics.yaw.airload_map import format_airload_map
from slung_sim.tools.stability import cli as stability_cli


def test_table_and_plots_for_both_presets(tmp_path, capsys):
    for preset in ("conex_42in", "conex_harper_7x9"):
        assert stability_cli.main(["--preset", preset, "--speeds", "0:20:21",
                                   "--sling-stiffness", "0.05", "--out", str(tmp_path)]) == 0
        printed = capsys.readouterr().out
        assert "static yaw divergence" in printed and "free air" in printed
        assert "(the preset's speed)" in printed
        for kind in ("root_locus", "growth_rate"):
            assert (tmp_path / f"{preset}_{kind}.png").stat().st_size > 0


def test_json_has_the_speeds_and_a_swivel_diverges_at_any_speed(tmp_path, capsys):
    assert stability_cli.main(["--speeds", "0:10:11", "--json", "--out", str(tmp_path)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["speeds_m_s"] == pytest.approx(list(np.linspace(0, 10, 11)))
    narrow = next(b for b in data["cases"][0]["branches"] if b["name"] == "narrow")
    assert narrow["static_divergence"]["speed_m_s"] == 0.0
    assert all(b["oscillatory_instability"] is None for case in data["cases"]
               for b in case["branches"])


def test_an_airload_map_is_used(tmp_path, capsys):
    yaw = np.arange(0.0, 360.0, 10.0)
    beta = np.radians(yaw)
    path = tmp_path / "map.csv"
    path.write_text(format_airload_map(yaw, np.sin(2 * beta), -0.3 * np.sin(2 * beta),
                                       0 * beta, 0.0276, 0.2217, comment="synthetic"))
    assert stability_cli.main(["--speeds", "0.5:10:11", "--airload-map", str(path), "--json",
                               "--out", str(tmp_path)]) == 0
    data = json.loads(capsys.readouterr().out)
    onsets = [b["oscillatory_instability"] for case in data["cases"] for b in case["branches"]]
    assert any(onset is not None for onset in onsets)


@pytest.mark.parametrize("args,message", [
    (["--speeds", "5:1:10"], "--speeds '5:1:10' needs 0 <= A < B"),
    (["--speeds", "a:b"], "must be A:B:N"),
    (["--preset", "nowhere"], "preset 'nowhere' not found"),
    (["--airload-map", "/nonexistent/map.csv"], "cannot read it"),
    (["--sling-stiffness", "-1"], "sling_yaw_stiffness_n_m_per_rad=-1.0"),
    (["--four-leg", "0.1,0.2"], "--four-leg '0.1,0.2'"),
    (["--section", "hexagon"], "section='hexagon'"),
])
def test_bad_input_is_one_line_and_status_2(tmp_path, capsys, args, message):
    assert stability_cli.main([*args, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_yaw_modules_do_not_import_rclpy_or_dask():
    import subprocess
    import sys
    from pathlib import Path
    source = Path(__file__).resolve().parents[2] / "ros_ws" / "src" / "slung_sim"
    code = ("import sys; import slung_sim.physics.walls.potential_yaw, "
            "slung_sim.physics.yaw.dynamics, "
            "slung_sim.physics.yaw.airload_map, slung_sim.physics.stability.modes, "
            "slung_sim.physics.stability.check, slung_sim.physics.stability.sweeps, "
            "slung_sim.tools.stability.cli, slung_sim.tools.yaw_sweep_cli; "
            "sys.exit(int('rclpy' in sys.modules) + 2 * int('distributed' in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], check=False,
                            env={"PYTHONPATH": str(source)}, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
