"""The stepped-speed schedule and the tracker the monitor feeds, on a stitched run."""
import bisect
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.modal.live import LiveMargin, MarginTracker, SpeedSchedule
from slung_sim.modal.sweep import Disturbance, SweepTask, run_speeds
from slung_sim.physics.stability.modes import analyse
from slung_sim.physics.yaw.dynamics import FourLegSling, YawConfig
from slung_sim.tunnel_speed import SpeedHistory, refusal_line, speed_refusal


def test_schedule_parses_and_steps():
    schedule = SpeedSchedule.parse("1.5:3.0:6", 20.0)
    assert schedule.speeds_m_s == pytest.approx([1.5, 1.8, 2.1, 2.4, 2.7, 3.0])
    assert schedule.speed_at(0.0) == 1.5 and schedule.speed_at(39.9) == pytest.approx(1.8)
    assert schedule.speed_at(1e6) == 3.0 and schedule.duration_s == 120.0


@pytest.mark.parametrize("text,dwell,match", [("1.5:3.0", 20, "A:B:N"),
                                              ("3:1.5:6", 20, "0 < A < B"),
                                              ("1.5:3:6", 0, "--dwell-s")])
def test_bad_schedules_are_refused(text, dwell, match):
    with pytest.raises(SlungSimError, match=match):
        SpeedSchedule.parse(text, dwell)


def test_tracker_predicts_from_a_stepped_run(base):
    config = base.replace(wall_model="images", forcing="none")
    yaw = YawConfig(four_leg_sling=FourLegSling(0.02, 0.05, 0.25))
    truth = analyse(config, yaw, np.linspace(0.0, 5.0, 51)).branch(
        "narrow").static_divergence.speed_m_s
    schedule = SpeedSchedule.parse(f"1.0:{0.85 * truth}:5", 20.0)
    # Stand-in for the graph: each dwell a run from the disturbance, stitched end to end.
    runs = run_speeds([SweepTask(config, yaw, s, Disturbance(duration_s=20.0,
                                                              second_amplitude=0.0))
                       for s in schedule.speeds_m_s])
    tracker = MarginTracker(settle_s=1.0)
    margins = []
    for index, run in enumerate(runs):
        for t, swing, psi in zip(run.time_s[:-1], run.swing_angle_rad, run.yaw_angle_rad):
            if tracker.add(index * schedule.dwell_s + t, run.speed_m_s,
                           {"swing": swing, "yaw": psi}):
                step = tracker.prediction()
                margins.append(step.margin)
    tracker.close_dwell()
    step = tracker.prediction()
    assert len(tracker.points) == 5 and not tracker.failures
    assert step.predicted.zero_speed_m_s == pytest.approx(truth, rel=0.03)
    assert step.margin == pytest.approx(0.15, abs=0.01)
    # No prediction from one or two dwells; the margin shrinks from the third on.
    assert len(margins) == 4 and all(math.isnan(m) for m in margins[:2])
    assert margins[2] > margins[3] > step.margin


def _stepped_samples(config, yaw, speeds, dwell_s):
    """Each speed's run from the disturbance, stitched end to end: [(t, speed, angles)]."""
    runs = run_speeds([SweepTask(config, yaw, s, Disturbance(duration_s=dwell_s,
                                                              second_amplitude=0.0))
                       for s in speeds])
    return [(index * dwell_s + t, run.speed_m_s, {"swing": swing, "yaw": psi})
            for index, run in enumerate(runs)
            for t, swing, psi in zip(run.time_s[:-1], run.swing_angle_rad, run.yaw_angle_rad)]


@pytest.fixture(scope="module")
def stepped(base):
    config = base.replace(wall_model="images", forcing="none")
    yaw = YawConfig(four_leg_sling=FourLegSling(0.02, 0.05, 0.25))
    schedule = SpeedSchedule.parse("1.5:3.0:4", 10.0)
    return schedule, _stepped_samples(config, yaw, schedule.speeds_m_s, schedule.dwell_s)


@pytest.mark.parametrize("delay_samples", [0, 100, 400])
def test_live_margin_equals_the_tracker_however_late_the_speeds_come(stepped, delay_samples):
    """The monitor's LiveMargin tags each sample with the speed in force at its stamp: a
    speed that arrives after the first samples of its dwell (within HOLD_S) changes
    nothing; the run's end identifies the last dwell."""
    schedule, samples = stepped
    reference = MarginTracker(settle_s=1.0)
    for t, speed, angles in samples:
        reference.add(t, speed, angles)
    reference.close_dwell()
    live = LiveMargin(settle_s=1.0)
    assert not live.sample(0.0, samples[0][2]) and not live.active   # no speed, no trend
    stamps = [k * schedule.dwell_s for k in range(len(schedule.speeds_m_s))]
    due = {bisect.bisect_left([t for t, _, _ in samples], stamp) + delay_samples: k
           for k, stamp in enumerate(stamps)}
    live.speed(stamps[0], schedule.speeds_m_s[0])
    for index, (t, _, angles) in enumerate(samples):
        if index in due and due[index] > 0:
            live.speed(stamps[due[index]], schedule.speeds_m_s[due[index]])
        live.sample(t, angles)
    assert len(live.tracker.points) == len(schedule.speeds_m_s) - 1
    assert live.end_at(samples[-1][0])
    assert live.late_speeds == 0
    assert [p.speed_m_s for p in live.tracker.points] == [p.speed_m_s for p in reference.points]
    expected = reference.prediction().predicted
    status = live.status()
    assert status.predicted_m_s == expected.zero_speed_m_s
    assert (status.low_m_s, status.high_m_s) == expected.band_m_s
    assert status.tunnel_speed_m_s == schedule.speeds_m_s[-1]
    assert status.margin == pytest.approx(expected.margin_at(schedule.speeds_m_s[-1]), rel=1e-12)
    assert status.speeds_identified == len(schedule.speeds_m_s)
    assert status.trend_speeds_m_s == tuple(expected.speeds_m_s)
    assert status.trend_values == tuple(expected.values)


def test_live_margin_before_a_trend_gives_the_points_and_no_prediction(stepped):
    schedule, samples = stepped
    live = LiveMargin(settle_s=1.0)
    live.speed(0.0, schedule.speeds_m_s[0])
    live.speed(schedule.dwell_s, schedule.speeds_m_s[1])
    end_s = 2 * schedule.dwell_s
    for t, _, angles in (s for s in samples if s[0] < end_s):
        live.sample(t, angles)
    assert len(live.tracker.points) == 1
    live.speed(end_s, math.nan)   # unknown from here: the dwell ends there, nothing added
    assert live.sample(end_s, samples[0][2])
    status = live.status()
    assert status.speeds_identified == 2 and math.isnan(status.predicted_m_s)
    assert math.isnan(status.margin) and math.isnan(status.tunnel_speed_m_s)
    assert status.trend_speeds_m_s == schedule.speeds_m_s[:2]
    assert all(v > 0.0 for v in status.trend_values)   # natural frequencies squared
    live.reset()   # the source's time went back: the latest speed stays in force
    assert live.active and not live.tracker.points and math.isnan(live.speeds.at(0.0))


@pytest.mark.parametrize("speed,match", [(math.nan, "unknown"), (math.inf, "not finite"),
                                         (-math.inf, "not finite"), (0.0, "> 0"),
                                         (-2.0, "> 0")])
def test_unfollowable_speeds_are_refused_with_the_reason(speed, match):
    reason = speed_refusal(speed)
    assert reason is not None and match in reason
    line = refusal_line("wall_aero", 10.0, speed, reason, 2.5)
    assert line.startswith("wall_aero: refused the tunnel speed of t=10 s") and "keeps 2.5" in line
    assert speed_refusal(2.5) is None


def test_speed_history_gives_the_speed_in_force():
    history = SpeedHistory()
    assert math.isnan(history.at(0.0)) and history.latest_stamp_s == -math.inf
    history.add(10.0, 2.0)
    history.add(0.0, 1.5)
    history.add(10.0, 2.1)   # the same stamp: replaced
    assert [history.at(t) for t in (-1.0, 0.0, 9.999, 10.0, 1e9)][1:] == [1.5, 1.5, 2.1, 2.1]
    assert math.isnan(history.at(-1.0)) and history.latest_m_s == 2.1 and len(history) == 2
