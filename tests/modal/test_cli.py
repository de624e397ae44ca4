"""slung-speed-sweep and slung-margin end to end: tables, JSON, plots, one-line errors."""
import json
import math

import numpy as np
import pytest

from slung_sim.bag.typestore import project_typestore
from slung_sim.bag.writer import BagWriter
from slung_sim.physics.yaw.airload_map import format_airload_map
from slung_sim.tools import margin_cli
from slung_sim.tools.speed_sweep import cli as speed_sweep_cli

FOUR_LEG = "0.02,0.05,0.25"
LOAD_STATE = "slung_interfaces/msg/LoadState"


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    assert speed_sweep_cli.main(["--four-leg", FOUR_LEG, "--speeds", "1.0:3.0:5",
                                 "--no-progress", "--save-runs", "--out", str(out)]) == 0
    return out, json.loads((out / "speed_sweep.json").read_text())


def test_sweep_writes_table_json_plot_and_runs(sweep):
    out, data = sweep
    assert (out / "speed_sweep.png").stat().st_size > 0
    assert len(data["speeds"]) == 5 and len(list(out.glob("run_*.csv"))) == 5
    truth = data["linear_truth"]["onset_speed_m_s"]
    assert data["linear_truth"]["onset"] == "static divergence"
    assert data["prediction"]["zero_speed_m_s"] == pytest.approx(truth, rel=0.03)
    low, high = data["prediction"]["band_m_s"]
    assert low < truth < high
    # The prediction exists from the third speed on, not before.
    assert [row["prediction"] is None for row in data["speeds"]] == [True, True, False,
                                                                     False, False]
    yaw = data["speeds"][0]["modes"]["yaw"]
    assert yaw["frequency_interval_rad_s"][0] < yaw["frequency_rad_s"] \
        < yaw["frequency_interval_rad_s"][1]


def test_stop_margin_stops_before_the_last_speed(tmp_path, capsys):
    assert speed_sweep_cli.main(["--four-leg", FOUR_LEG, "--speeds", "1.0:3.4:9",
                                 "--stop-margin", "0.3", "--second-amplitude", "0",
                                 "--no-progress", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "speed_sweep.json").read_text())
    assert data["ending"].startswith("stopped: the predicted margin")
    assert len(data["speeds"]) < 9
    assert data["speeds"][-1]["margin"] < 0.3
    assert all(row["margin"] >= 0.3 for row in data["speeds"][:-1] if row["margin"] is not None)


@pytest.mark.slow
def test_dask_gives_what_the_batch_gives(tmp_path):
    results = []
    for extra in ([], ["--dask"]):
        out = tmp_path / ("dask" if extra else "batch")
        assert speed_sweep_cli.main(["--four-leg", FOUR_LEG, "--speeds", "1.0:3.0:4",
                                     "--duration", "15", "--no-progress", "--out", str(out),
                                     *extra]) == 0
        results.append(json.loads((out / "speed_sweep.json").read_text())["prediction"])
    assert results[0]["zero_speed_m_s"] == pytest.approx(results[1]["zero_speed_m_s"],
                                                         rel=1e-9)


@pytest.mark.slow
def test_an_airload_map_gives_an_oscillatory_onset(tmp_path):
    yaw = np.arange(0.0, 360.0, 10.0)
    beta = np.radians(yaw)
    path = tmp_path / "map.csv"
    path.write_text(format_airload_map(yaw, np.sin(2 * beta), -0.3 * np.sin(2 * beta),
                                       0 * beta, 0.16625 ** 2, 0.22167, comment="synthetic"))
    assert speed_sweep_cli.main(["--airload-map", str(path), "--roll-damping", "0.02",
                                 "--speeds", "0.7:2.0:6", "--duration", "40", "--no-progress",
                                 "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "speed_sweep.json").read_text())
    assert data["linear_truth"]["onset"] == "oscillatory onset"
    assert data["prediction"]["kind"] == "damping"
    assert data["prediction"]["zero_speed_m_s"] == pytest.approx(
        data["linear_truth"]["onset_speed_m_s"], rel=0.05)


def test_margin_from_the_sweeps_csvs(sweep, tmp_path, capsys):
    out, data = sweep
    runs = sorted(out.glob("run_*.csv"))
    speeds = [float(path.stem.split("_")[1][:-3]) for path in runs]
    args = [str(p) for p in runs] + [a for s in speeds for a in ("--speed", str(s))]
    assert margin_cli.main([*args, "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "static divergence" in printed
    result = json.loads((tmp_path / "margin.json").read_text())
    truth = data["linear_truth"]["onset_speed_m_s"]
    assert result["prediction"]["zero_speed_m_s"] == pytest.approx(truth, rel=0.03)
    assert (tmp_path / "margin.png").stat().st_size > 0


def _write_bag(path, run_csv):
    rows = np.loadtxt(run_csv, delimiter=",", skiprows=2)
    store = project_typestore()
    types = store.types
    with BagWriter(path) as bag:
        bag.add_topic("/slung/load_state", LOAD_STATE)
        for time_s, swing, yaw in rows[::5]:
            stamp = round(time_s * 1e9) + 10**9
            message = types[LOAD_STATE](
                header=types["std_msgs/msg/Header"](
                    stamp=types["builtin_interfaces/msg/Time"](sec=stamp // 10**9,
                                                               nanosec=stamp % 10**9),
                    frame_id="tunnel"),
                source=0, step_index=0, swing_angle_rad=swing, swing_rate_rad_s=math.nan,
                yaw_angle_rad=yaw, yaw_rate_rad_s=math.nan,
                centre_position_m=types["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                centre_velocity_m_s=types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                contract_version=2, yaw_ambiguity=0, pitch_angle_rad=0.0, pitch_rate_rad_s=0.0)
            bag.write("/slung/load_state", stamp, bytes(store.serialize_cdr(message,
                                                                            LOAD_STATE)))


@pytest.mark.slow
def test_margin_from_bags(sweep, tmp_path):
    out, data = sweep
    runs = sorted(out.glob("run_*.csv"))[:4]
    args = []
    for index, run in enumerate(runs):
        bag = tmp_path / f"bag{index}"
        _write_bag(bag, run)
        args += [str(bag), "--speed", run.stem.split("_")[1][:-3]]
    assert margin_cli.main([*args, "--json", "--out", str(tmp_path / "out")]) == 0
    result = json.loads((tmp_path / "out" / "margin.json").read_text())
    assert result["runs"][0]["channels"] == ["swing", "yaw"]
    assert result["prediction"]["zero_speed_m_s"] == pytest.approx(
        data["linear_truth"]["onset_speed_m_s"], rel=0.03)


@pytest.mark.parametrize("tool,args,message", [
    ("sweep", ["--speeds", "1:3"], "must be A:B:N"),
    ("sweep", ["--speeds", "0:3:5"], "needs A > 0"),
    ("sweep", ["--speeds", "3:1:5"], "needs 0 <= A < B"),
    ("sweep", ["--speeds", "1:3:5", "--stop-margin", "1.5"], "--stop-margin 1.5"),
    ("sweep", ["--speeds", "1:3:5", "--preset", "nowhere"], "preset 'nowhere' not found"),
    ("margin", ["nowhere.csv", "--speed", "1"], "does not exist"),
    ("margin", ["a.csv", "b.csv", "--speed", "1"], "2 runs but 1 --speed"),
])
def test_bad_input_is_one_line_and_status_2(tmp_path, capsys, tool, args, message):
    main = speed_sweep_cli.main if tool == "sweep" else margin_cli.main
    assert main([*args, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_csv_that_is_not_a_run_is_refused(tmp_path, capsys):
    path = tmp_path / "flat.csv"
    path.write_text("time_s,swing_angle_rad\n" + "".join(f"{i * 0.01},0.0\n"
                                                          for i in range(200)))
    assert margin_cli.main([str(path), "--speed", "1", "--out", str(tmp_path)]) == 2
    assert "oscillatory" in capsys.readouterr().err
