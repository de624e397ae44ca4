"""The closed-loop run's picture (slung_sim.plots.run_plot), from a bag written here."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from bag.bag_samples import LOAD_STATE, load_state
from message_samples import NO_MARGIN_TREND, PITCH_LOCKED_WALL_FORCE

from slung_sim.bag.typestore import project_typestore
from slung_sim.bag.writer import BagWriter
from slung_sim.plots.run_plot import alert_times, plot_run, run_series_from_bag

WALL_FORCE = 'slung_interfaces/msg/WallForce'
DIVERGENCE = 'slung_interfaces/msg/DivergenceStatus'
#: The verdict at each 0.5 s of the run: two alerts, GROWING at 1.5 s, DIVERGED at 2.5 s,
#: and a GROWING after a STABLE at 3.5 s (a third).
VERDICTS = [0, 1, 1, 2, 2, 3, 1, 2]


def _header(types, stamp_ns: int):
    return types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=stamp_ns // 10**9,
                                                   nanosec=stamp_ns % 10**9),
        frame_id='tunnel')


def write_run(path: Path) -> None:
    store = project_typestore()
    types = store.types
    with BagWriter(path) as bag:
        bag.add_topic('/slung/load_state', LOAD_STATE)
        bag.add_topic('/slung/wall_force', WALL_FORCE)
        bag.add_topic('/slung/divergence', DIVERGENCE)
        for step in range(4000):
            stamp_ns = step * 1_000_000
            bag.write('/slung/load_state', stamp_ns, bytes(store.serialize_cdr(
                load_state(step, stamp_ns), LOAD_STATE)))
            force = types[WALL_FORCE](
                header=_header(types, stamp_ns), step_index=step, model=1, model_name='paper',
                image_count=2, lateral_force_n=math.sin(0.01 * step), pivot_moment_n_m=0.0,
                positive_wall_force_n=0.0, negative_wall_force_n=0.0,
                image_positions_m=np.zeros(2), blockage_velocity_ratio=1.0,
                stiffness_n_per_m=0.0, contract_version=3, yaw_moment_n_m=math.nan,
                airload_side_force_n=math.nan, **PITCH_LOCKED_WALL_FORCE)
            bag.write('/slung/wall_force', stamp_ns, bytes(store.serialize_cdr(force,
                                                                              WALL_FORCE)))
        for k, state in enumerate(VERDICTS):
            stamp_ns = k * 500_000_000
            status = types[DIVERGENCE](
                header=_header(types, stamp_ns), state=state, trigger=0,
                amplitude_rad=0.1 + 0.01 * k, growth_rate_per_s=0.0,
                growth_factor_per_cycle=1.0, damping_ratio=0.0, frequency_rad_s=4.5,
                time_to_threshold_s=math.inf, amplitude_threshold_rad=0.7,
                growth_rate_threshold_per_s=0.004, growth_rate_clear_per_s=0.002,
                min_cycles=5.0, source_topic='/slung/load_state', window_sample_count=k,
                nan_sample_count=0, loop_health=0, watched_angle=0, **NO_MARGIN_TREND)
            bag.write('/slung/divergence', stamp_ns, bytes(store.serialize_cdr(status,
                                                                              DIVERGENCE)))


def test_the_run_series_and_its_alerts_come_from_the_bag(tmp_path: Path) -> None:
    write_run(tmp_path / 'bag')
    series = run_series_from_bag(tmp_path / 'bag')
    assert series.swing_angle_rad.size == 4000 and series.lateral_force_n.size == 4000
    np.testing.assert_array_equal(series.verdict, VERDICTS)
    assert series.amplitude_threshold_rad == 0.7
    changes = [(0.5 * k, state) for k, state in enumerate(VERDICTS)
               if state >= 2 and (k == 0 or VERDICTS[k - 1] != state)]
    assert alert_times(series) == changes == [(1.5, 2), (2.5, 3), (3.5, 2)]
    png = plot_run(series, tmp_path / 'run.png', 'test run')
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_a_bag_without_the_force_and_the_verdicts_still_plots(tmp_path: Path) -> None:
    from bag.bag_samples import write_stream
    write_stream(tmp_path / 'bag', 500)
    series = run_series_from_bag(tmp_path / 'bag')
    assert series.lateral_force_n.size == 0 and alert_times(series) == []
    assert math.isnan(series.amplitude_threshold_rad)
    assert plot_run(series, tmp_path / 'run.png', 'angle only').is_file()


def test_a_free_yaw_run_plots_its_yaw_and_a_locked_one_does_not(tmp_path: Path) -> None:
    write_run(tmp_path / 'bag')
    recorded = run_series_from_bag(tmp_path / 'bag')
    # The sample states carry a measured yaw of -0.5 rad.
    np.testing.assert_array_equal(recorded.yaw_angle_rad, -0.5)
    assert recorded.has_yaw and np.isnan(recorded.yaw_moment_n_m).all()
    # A locked simulator's yaw is 0, a camera's NaN: no yaw drawn.
    time_s = recorded.state_time_s
    locked = recorded._replace(yaw_angle_rad=np.zeros_like(time_s))
    assert not locked.has_yaw
    assert not recorded._replace(yaw_angle_rad=np.full_like(time_s, np.nan)).has_yaw
    yawed = locked._replace(yaw_angle_rad=0.5 * np.sin(time_s),
                            yaw_moment_n_m=np.cos(locked.force_time_s))
    assert yawed.has_yaw
    figures = [plot_run(series, tmp_path / f'{name}.png', name).read_bytes()
               for name, series in (('locked', locked), ('yawed', yawed))]
    assert figures[0] != figures[1]
