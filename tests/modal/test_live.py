"""The stepped-speed schedule and the tracker the monitor would feed, on a stitched run."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.modal.live import MarginTracker, SpeedSchedule
from slung_sim.modal.sweep import Disturbance, SweepTask, run_speeds
from slung_sim.physics.stability import analyse
from slung_sim.physics.yaw_dynamics import FourLegSling, YawConfig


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
