"""slung-cases end to end (quick), and the pure modules never importing ROS."""
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

from slung_sim.physics.presets import MEASURED_FREQUENCY_42IN_RAD_S, load_preset
from slung_sim.tools import cases_cli

SOURCE_ROOT = Path(__file__).resolve().parents[2] / "ros_ws" / "src"
#: Where the project's Python packages live, by import name.
PACKAGE_DIRECTORIES = {"slung_sim": SOURCE_ROOT / "slung_sim" / "slung_sim",
                       "slung_vision": SOURCE_ROOT / "slung_vision" / "slung_vision"}
#: The ROS plumbing: the only subpackages allowed to import rclpy and the messages.
PLUMBING = ("slung_sim.nodes", "slung_sim.ros_common", "slung_vision.nodes")
#: What a pure module must never pull in.
ROS_MODULES = ("rclpy", "slung_interfaces", "rosidl_runtime_py")


def pure_modules() -> list[str]:
    """Every module of the packages outside the plumbing, found by walking the sources."""
    names = []
    for package, directory in PACKAGE_DIRECTORIES.items():
        names.append(package)
        for module in pkgutil.walk_packages([str(directory)], prefix=f"{package}."):
            if not module.name.startswith(tuple(f"{p}." for p in PLUMBING) + PLUMBING):
                names.append(module.name)
    return sorted(names)


def ros_modules_imported_by(modules: list[str]) -> str:
    """Import ``modules`` in a fresh interpreter that sees only the sources; return the ROS
    modules that ended up loaded (space separated), or the error."""
    code = (f"import importlib, sys\nfor name in {modules!r}: importlib.import_module(name)\n"
            f"print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in "
            f"{ROS_MODULES!r})))")
    path = ":".join(str(directory.parent) for directory in PACKAGE_DIRECTORIES.values())
    result = subprocess.run([sys.executable, "-c", code], env={"PYTHONPATH": path},
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return result.stdout.strip()


def test_the_pure_modules_are_found():
    modules = pure_modules()
    for expected in ("slung_sim.physics.pendulum.integrate", "slung_sim.monitor.divergence",
                     "slung_sim.bag.reader", "slung_sim.tools.cases_cli",
                     "slung_vision.video"):
        assert expected in modules
    assert not [m for m in modules if m.startswith(PLUMBING)]


def test_no_pure_module_imports_ros():
    modules = pure_modules()
    loaded = ros_modules_imported_by(modules)
    if loaded:
        # Name the culprits, one module per interpreter (only when the test fails).
        culprits = {m: found for m in modules if (found := ros_modules_imported_by([m]))}
        pytest.fail(f"pure modules import ROS: {culprits}")


def test_the_purity_check_can_fail():
    assert "rclpy" in ros_modules_imported_by(["slung_sim.ros_common.runner"]).split()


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
    preset = load_preset("conex_42in")
    assert f"{MEASURED_FREQUENCY_42IN_RAD_S} rad/s" in printed
    assert f"{preset.small_angle_frequency_rad_s:.4f} rad/s" in printed
    rows = [line for line in printed.splitlines() if line.startswith(("1 ", "2 ", "4 "))]
    verdicts = {line.split()[0]: line.split()[-1] for line in rows}
    assert verdicts == {"1": "stable", "2": "stable", "4": "amplifying"}


def test_slung_cases_rejects_a_bad_wall_model(tmp_path, capsys):
    assert cases_cli.main(["--quick", "--out", str(tmp_path), "--wall-models", "mirrors"]) == 2
    assert "wall_model='mirrors'" in capsys.readouterr().err
