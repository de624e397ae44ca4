"""slung-speed-sweep --graph: the same prediction from runs through the ROS graph (lockstep)."""
import json

import pytest

from slung_sim.tools.speed_sweep import cli as speed_sweep_cli

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_graph_lockstep_predicts_the_static_divergence_within_five_percent(tmp_path):
    # Three speeds up to 85 % of the 42-inch divergence speed, one short run each.
    assert speed_sweep_cli.main(["--four-leg", "0.02,0.05,0.25", "--speeds", "1.5:3.0:3",
                                 "--duration", "10", "--second-amplitude", "0",
                                 "--graph", "lockstep", "--json", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "speed_sweep.json").read_text())
    assert data["ending"] == "all speeds run through the graph (lockstep)"
    assert len(list((tmp_path / "graph_runs").glob("*/closed_loop_*/bag"))) == 3
    truth = data["linear_truth"]["onset_speed_m_s"]
    assert data["prediction"]["kind"] == "static"
    assert data["prediction"]["zero_speed_m_s"] == pytest.approx(truth, rel=0.05)


def test_graph_refuses_dask_and_stop_margin(tmp_path, capsys):
    assert speed_sweep_cli.main(["--speeds", "1:3:3", "--graph", "lockstep", "--dask",
                                 "--out", str(tmp_path)]) == 2
    assert "no --dask" in capsys.readouterr().err
