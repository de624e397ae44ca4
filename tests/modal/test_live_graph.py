"""Live, in the graph: ``slung-closed-loop --speed-schedule`` in lockstep, the monitor's
prediction against the offline tracker on the same (recorded) samples and against
slung-stability's static divergence."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from slung_sim.bag.reader import BagReader
from slung_sim.modal.live import MarginTracker, SpeedSchedule
from slung_sim.physics.stability.modes import analyse
from slung_sim.physics.yaw.dynamics import FourLegSling, YawConfig
from slung_sim.tunnel_speed import SpeedHistory

pytestmark = pytest.mark.ros

#: The issue's tolerance for the graph in lockstep, runs up to 85 % of the divergence
#: speed (issue 20, Targets) [-].
GRAPH_TOLERANCE = 0.05
FOUR_LEG = (0.02, 0.05, 0.25)


def _seconds(stamp_ns: int) -> float:
    """A stamp as the monitor reads it (monitor.cdr.AngleSample.time_s)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return sec + nanosec * 1e-9


def test_stepped_run_predicts_live_what_the_tracker_and_the_model_give(
        ros_graph, base, tmp_path: Path) -> None:
    from slung_interfaces.msg import DivergenceStatus
    from slung_sim.nodes.monitor_node import MONITOR_SPECS
    defaults = {spec.name: spec.default for spec in MONITOR_SPECS}
    config = base.replace(wall_model="images", forcing="none")
    yaw = YawConfig(four_leg_sling=FourLegSling(*FOUR_LEG))
    truth = analyse(config, yaw, np.linspace(0.0, 5.0, 51)).branch(
        "narrow").static_divergence.speed_m_s
    text = f"1.5:{0.85 * truth!r}:4"
    schedule = SpeedSchedule.parse(text, 8.0)
    job = ros_graph.start(
        "slung_sim", "slung-closed-loop", "--case", "2", "--yaw", "free", "--four-leg",
        ",".join(map(str, FOUR_LEG)), "--initial-angle-deg", "2", "--initial-yaw-deg", "2",
        "--speed-schedule", text, "--dwell-s", repr(schedule.dwell_s), "--no-plot",
        "--out-dir", str(tmp_path))
    assert job.wait_for_exit(300) == 0, job.output()
    output = job.output()
    assert "Traceback" not in output
    assert f"finished at t={schedule.duration_s:.3f} s" in output, output
    bag = Path(re.search(r"bag:\s+(\S+)", output).group(1))

    # What was recorded: the speeds as published, every state, the monitor's verdicts.
    with BagReader(bag) as reader:
        speeds = reader.read_topic_arrays("/tunnel/freestream_speed")
        states = reader.read_topic_arrays("/slung/load_state")
        statuses = [reader.deserialize(m) for m in reader.messages(["/slung/divergence"])]
    assert list(speeds["speed_m_s"]) == list(schedule.speeds_m_s)
    history = SpeedHistory()
    for stamp_ns, speed in zip(speeds["stamp_ns"], speeds["speed_m_s"]):
        history.add(_seconds(stamp_ns), speed)
    assert [history.at(k * schedule.dwell_s) for k in range(4)] == list(schedule.speeds_m_s)
    # The schedule was published whole before the run: wall_aero switched at the first
    # state at or after each stamp, the same step in every run.
    wall_aero_log = (bag.parent / "logs" / "wall_aero.log").read_text()
    dt = config.dt_s
    switches = [int(m.group(1)) + 1 for m in re.finditer(
        r"tunnel speed \S+ m/s \(of t=\S+ s\) from the state after (\d+) on", wall_aero_log)]
    assert switches == [math.ceil(k * schedule.dwell_s / dt - 1e-9) for k in range(1, 4)], \
        wall_aero_log

    # The offline tracker on the same samples, each at the speed in force at its stamp.
    tracker = MarginTracker(settle_s=defaults["margin_settle_s"])
    for stamp_ns, swing, psi in zip(states["stamp_ns"], states["swing_angle_rad"],
                                    states["yaw_angle_rad"]):
        time_s = _seconds(stamp_ns)
        tracker.add(time_s, history.at(time_s), {"swing": swing, "yaw": psi})
    tracker.close_dwell()
    assert len(tracker.points) == len(schedule.speeds_m_s) and not tracker.failures
    expected = tracker.prediction()

    final = statuses[-1]
    assert final.speeds_identified == len(schedule.speeds_m_s)
    assert final.tunnel_speed_m_s == schedule.speeds_m_s[-1]
    assert final.predicted_divergence_speed_m_s == pytest.approx(
        expected.predicted.zero_speed_m_s, rel=1e-9)
    assert (final.predicted_divergence_speed_low_m_s,
            final.predicted_divergence_speed_high_m_s) == pytest.approx(
        expected.predicted.band_m_s, rel=1e-9)
    assert final.margin_at_tunnel_speed == pytest.approx(expected.margin, rel=1e-9)
    assert list(final.trend_speeds_m_s) == pytest.approx(list(expected.predicted.speeds_m_s))
    # ... and the model's static divergence, within the tolerance for the graph.
    # (Not "in the band": the band is the fits' own scatter, and a stepped run's yaw
    # amplitude drifts from dwell to dwell, a bias it does not cover.)
    assert final.predicted_divergence_speed_m_s == pytest.approx(truth, rel=GRAPH_TOLERANCE)
    assert final.predicted_divergence_speed_low_m_s < final.predicted_divergence_speed_m_s \
        < final.predicted_divergence_speed_high_m_s

    # The warning: below margin_warning, before the amplitude threshold.
    warned = [s for s in statuses if s.trigger == DivergenceStatus.TRIGGER_MARGIN]
    assert (final.margin_at_tunnel_speed < defaults["margin_warning"]) == bool(warned)
    assert warned and all(s.state < DivergenceStatus.STATE_DIVERGED
                          and s.amplitude_rad < s.amplitude_threshold_rad for s in warned)
    assert all(s.margin_at_tunnel_speed < s.margin_warning for s in warned)
    assert "MARGIN WARNING t=" in output
    # Before three speeds, no prediction, and the statuses say so.
    early = [s for s in statuses if 0 < s.speeds_identified < 3]
    assert early and all(math.isnan(s.predicted_divergence_speed_m_s) for s in early)


@pytest.mark.parametrize("flags, reason", [
    (["--speed-schedule", "1.5:3.0"], "must be A:B:N"),
    (["--speed-schedule", "3:1.5:4"], "needs 0 < A < B and 2 <= N <= 100"),
    (["--speed-schedule", "1.5:3:101"], "needs 0 < A < B and 2 <= N <= 100"),
    (["--speed-schedule", "1.5:3:4", "--dwell-s", "0"], "--dwell-s 0.0 must be > 0 s"),
    (["--dwell-s", "5"], "--dwell-s needs --speed-schedule")])
def test_a_bad_schedule_is_one_error_line_and_status_2(flags, reason, tmp_path, capsys):
    from slung_sim.tools.closed_loop import run as closed_loop
    assert closed_loop.main([*flags, "--out-dir", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    errors = [line for line in captured.err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and reason in errors[0], captured
    assert "Traceback" not in captured.err and not list(tmp_path.iterdir())
