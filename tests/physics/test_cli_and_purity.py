"""slung-cases end to end (quick), and the physics never importing rclpy."""
import subprocess
import sys
from pathlib import Path

import pytest

from slung_sim.tools import cases_cli

SOURCE = Path(__file__).resolve().parents[2] / "ros_ws" / "src" / "slung_sim"


def test_physics_and_cases_cli_do_not_import_rclpy():
    code = ("import sys; import slung_sim.physics.cases, slung_sim.physics.analysis, "
            "slung_sim.physics.presets, slung_sim.tools.cases_cli; "
            "sys.exit('rclpy' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], env={"PYTHONPATH": str(SOURCE)},
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


@pytest.mark.slow
def test_slung_cases_quick_writes_series_plots_and_the_table(tmp_path, capsys):
    assert cases_cli.main(["--quick", "--out", str(tmp_path), "--wall-models", "images"]) == 0
    printed = capsys.readouterr().out
    for stem in ("case1", "case3", "case2_images", "case4_images", "case5_tunnels_images"):
        assert (tmp_path / f"{stem}.png").stat().st_size > 0
    for stem in ("case1", "case2_images", "case5_harper_images", "case5_flatness_images"):
        assert (tmp_path / f"{stem}.csv").read_text().count("\n") > 3
    for parameter in ("tunnel_width_m", "box_width_m", "flatness"):
        assert (tmp_path / f"case5_{parameter}.png").exists()
    header = printed.splitlines()[0]
    for column in ("case", "wall model", "frequency [rad/s]", "amplitude at 10 s [deg]",
                   "growth factor", "verdict"):
        assert column in header
    assert "3.7 rad/s" in printed and "4.5100 rad/s" in printed
    rows = [line for line in printed.splitlines() if line.startswith(("1 ", "2 ", "4 "))]
    verdicts = {line.split()[0]: line.split()[-1] for line in rows}
    assert verdicts == {"1": "stable", "2": "stable", "4": "amplifying"}


def test_slung_cases_rejects_a_bad_wall_model(tmp_path, capsys):
    assert cases_cli.main(["--quick", "--out", str(tmp_path), "--wall-models", "mirrors"]) == 2
    assert "wall_model='mirrors'" in capsys.readouterr().err
