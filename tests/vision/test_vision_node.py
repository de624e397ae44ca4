"""The vision node as a process, through tests/ros_harness.py, on rendered videos.

Videos: 320x240 px, 30 fps, FFV1 in .mkv (lossless), rendered in tmp_path with truth.
"""
from __future__ import annotations

import math
import re
import signal

import numpy as np
import pytest

# The process tests need the built workspace (source env.sh); the pure suite runs without.
pytest.importorskip('slung_interfaces.msg', reason='ROS workspace not sourced (source env.sh)')

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import Image
from vision.vision_helpers import CENTRE_DISTANCE_M, pendulum_trace, small_geometry

from slung_interfaces.msg import DivergenceStatus, DragEstimate, LoadState, TrackedAngle
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import seconds_from_stamp
from slung_sim.ros_common.qos import IMAGE_QOS, IMAGE_TOPIC
from slung_vision.drag import drag_coefficient, dynamic_pressure_pa, trailing_angle_rad
from slung_vision.render.planar import CLEAN_EFFECTS, RenderEffects, read_truth_csv, render_video

pytestmark = pytest.mark.ros


def render(tmp_path, name, t, theta, geometry, effects=CLEAN_EFFECTS):
    video = tmp_path / f'{name}.mkv'
    truth = read_truth_csv(render_video(video, t, theta, geometry, effects))
    return video, truth


def start_vision(ros_graph, video, geometry, **parameters):
    values = {'video_path': str(video), 'pivot_u_px': geometry.pivot_u_px,
              'pivot_v_px': geometry.pivot_v_px, 'realtime': False,
              'centre_distance_m': CENTRE_DISTANCE_M}
    values.update(parameters)
    return ros_graph.start('slung_vision', 'vision', parameters=values)


def test_publishes_tracked_angle_and_load_state_for_every_frame(ros_graph, tmp_path) -> None:
    amplitude = math.radians(28.0)
    t, theta = pendulum_trace(amplitude, 4.5, 6.0)
    geometry = small_geometry(amplitude, leave_frame_rad=math.radians(23.0))
    video, truth = render(tmp_path, 'swing', t, theta, geometry)
    frames = truth['frame_index'].size
    probe = ros_graph.probe
    tracked = probe.subscribe(qos.TRACKED_ANGLE_TOPIC, TrackedAngle, qos.STATE_QOS)
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, qos.STATE_QOS)
    vision = start_vision(ros_graph, video, geometry, start_time_s=100.0,
                          wait_for_subscribers=2)
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, frames, timeout_s=60)
    probe.wait_for_messages(qos.TRACKED_ANGLE_TOPIC, frames, timeout_s=10)
    assert vision.wait_for_exit(30) == 0
    assert f'done: {frames} frames' in vision.output()
    # TrackedAngle: the tracker's numbers, one per frame, in order, stamped with the
    # video's frame times plus the start time.
    assert [m.frame_index for m in tracked] == list(range(frames))
    stamps = np.array([seconds_from_stamp(m.header.stamp) for m in tracked])
    assert np.allclose(stamps, 100.0 + truth['time_s'], atol=1e-3)
    angle = np.array([m.swing_angle_rad for m in tracked])
    confidence = np.array([m.confidence for m in tracked])
    out_of_view = truth['in_view'] == 0
    assert np.count_nonzero(out_of_view) > 10
    assert np.all(np.isnan(angle[out_of_view])) and np.all(confidence[out_of_view] == 0.0)
    good = np.isfinite(angle)
    assert np.count_nonzero(good) > 0.4 * frames
    assert np.sqrt(np.mean(np.degrees(angle[good] - truth['swing_angle_rad'][good]) ** 2)) < 0.3
    assert all(m.header.frame_id == 'camera_optical' and math.isnan(m.trailing_angle_rad)
               for m in tracked)
    # LoadState: the same angles, source VISION, tunnel frame, rates by differences.
    assert [m.step_index for m in states] == list(range(frames))
    assert all(m.source == LoadState.SOURCE_VISION and m.header.frame_id == 'tunnel'
               for m in states)
    state_angle = np.array([m.swing_angle_rad for m in states])
    assert np.array_equal(np.isnan(state_angle), np.isnan(angle))
    assert np.allclose(state_angle[good], angle[good])
    rate = np.array([m.swing_rate_rad_s for m in states])
    exact_rate = np.interp(truth['time_s'], t, np.gradient(theta, t))
    central = good.copy()
    central[1:-1] &= good[:-2] & good[2:]
    central[[0, -1]] = False
    one_sided = good & ~central
    assert np.all(np.isfinite(rate[good]))
    # Central differences: error ~ A w^3 dt^2 / 6; one-sided ones ~ A w^2 dt / 2. Matroska
    # keeps frame times in whole milliseconds, so each difference also carries up to
    # 1 ms of timing error over its 2 dt (or dt).
    omega, dt = 4.5, 1.0 / 30.0
    timing = np.abs(exact_rate) * 1e-3
    error = np.abs(rate - exact_rate)
    assert np.all(error[central]
                  < 1.5 * amplitude * omega ** 3 * dt ** 2 / 6 + timing[central] / (2 * dt))
    assert np.all(error[one_sided] < amplitude * omega ** 2 * dt / 2 + timing[one_sided] / dt)
    y = np.array([m.centre_position_m.y for m in states])
    assert np.allclose(y[good], CENTRE_DISTANCE_M * np.sin(angle[good]))
    assert np.all(np.isnan(rate[~good])) and np.all(np.isnan(y[~good]))


def test_a_recorder_started_first_keeps_every_frame(ros_graph, tmp_path) -> None:
    """The vision node publishes from its first frame without waiting for anyone (its
    default); a recorder already running must still get every frame, not only those
    after its next discovery poll."""
    from slung_sim.bag.reader import read_topic_arrays

    amplitude = math.radians(20.0)
    t, theta = pendulum_trace(amplitude, 4.5, 4.0)
    geometry = small_geometry(amplitude)
    video, truth = render(tmp_path, 'recorded', t, theta, geometry)
    frames = truth['frame_index'].size
    bag = tmp_path / 'bag'
    recorder = ros_graph.start('slung_sim', 'recorder', parameters={'output': str(bag)})
    recorder.wait_for_output('subscribed to /slung/tracked_angle')
    vision = start_vision(ros_graph, video, geometry)
    assert vision.wait_for_exit(60) == 0
    assert recorder.stop(signal.SIGINT) == 0
    for topic in (qos.TRACKED_ANGLE_TOPIC, qos.LOAD_STATE_TOPIC):
        arrays = read_topic_arrays(bag, topic)
        assert list(arrays['frame_index' if topic == qos.TRACKED_ANGLE_TOPIC
                           else 'step_index']) == list(range(frames)), topic


def test_closed_chain_case4_video_monitor_verdict_equals_the_simulation(ros_graph,
                                                                      tmp_path) -> None:
    from slung_sim.monitor.divergence import detect_over_trace
    from slung_sim.physics.cases import case_config
    from slung_sim.physics.pendulum.integrate import simulate
    from slung_sim.physics.presets import load_preset

    base = load_preset('conex_42in').replace(initial_angle_rad=math.radians(30.0), duration_s=30.0)
    config = case_config(4, base, gain_s=base.forcing_gain_s)
    trajectory = simulate(config)
    assert trajectory.ok
    simulated = detect_over_trace(trajectory.time_s, trajectory.swing_angle_rad)
    geometry = small_geometry(float(np.max(np.abs(trajectory.swing_angle_rad))),
                              centre_distance_m=config.centre_distance_m,
                              box_width_m=config.box_width_m, box_height_m=config.box_height_m)
    video, truth = render(tmp_path, 'case4', trajectory.time_s, trajectory.swing_angle_rad,
                          geometry, RenderEffects(noise_std=3.0, exposure_fraction=0.5))
    probe = ros_graph.probe
    statuses = probe.subscribe(qos.DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    monitor = ros_graph.start('slung_sim', 'monitor', parameters={'source_type': 'LoadState'})
    vision = start_vision(ros_graph, video, geometry, realtime=True, playback_speed=6.0,
                          wait_for_subscribers=1, centre_distance_m=config.centre_distance_m)
    assert vision.wait_for_exit(60) == 0, vision.output()
    end_s = float(truth['time_s'][-1])
    probe.wait_for_messages(qos.DIVERGENCE_TOPIC, 1, timeout_s=30,
                            predicate=lambda m: seconds_from_stamp(m.header.stamp) >= end_s - 0.1)
    final = statuses[-1]
    assert simulated.final is not None
    assert final.state == simulated.final.state, (final, simulated.final, monitor.output())
    assert final.state in (DivergenceStatus.STATE_GROWING, DivergenceStatus.STATE_DIVERGED)
    assert final.nan_sample_count == 0


def test_side_view_publishes_the_drag_estimate(ros_graph, tmp_path) -> None:
    mass, speed, area, cd = 1.483, 6.7056, 0.027642, 1.1
    q = dynamic_pressure_pa(1.225, speed)
    phi = trailing_angle_rad(mass, cd, q, area)
    t = np.linspace(0.0, 3.0, 301)
    geometry = small_geometry(phi + 0.01)
    video, truth = render(tmp_path, 'side', t, np.full_like(t, phi), geometry,
                          RenderEffects(noise_std=2.0))
    probe = ros_graph.probe
    estimates = probe.subscribe(qos.DRAG_TOPIC, DragEstimate, qos.STATUS_QOS)
    tracked = probe.subscribe(qos.TRACKED_ANGLE_TOPIC, TrackedAngle, qos.STATE_QOS)
    vision = start_vision(ros_graph, video, geometry, camera_view='side', mass_kg=mass,
                          freestream_speed_m_s=speed, reference_area_m2=area,
                          drag_window_s=1.0, wait_for_subscribers=1)
    assert vision.wait_for_exit(30) == 0, vision.output()
    probe.wait_for_messages(qos.DRAG_TOPIC, 1, timeout_s=20,
                            predicate=lambda m: seconds_from_stamp(m.header.stamp) >= 2.99)
    final = estimates[-1]
    assert final.drag_coefficient == pytest.approx(cd, rel=0.01)
    assert final.drag_coefficient == pytest.approx(
        drag_coefficient(mass, final.trailing_angle_rad, q, area), rel=1e-9)
    assert final.dynamic_pressure_pa == pytest.approx(q) and final.mass_kg == mass
    assert final.sample_count == 31   # 1 s window at 30 fps, both ends in
    assert len(estimates) >= 5        # every half window
    probe.wait_for_messages(qos.TRACKED_ANGLE_TOPIC, truth['frame_index'].size, timeout_s=10)
    assert all(math.isnan(m.swing_angle_rad) for m in tracked)
    # A side camera does not see the swing: no LoadState.
    assert probe.node.count_publishers(qos.LOAD_STATE_TOPIC) == 0


def test_annotated_images_when_asked(ros_graph, tmp_path) -> None:
    t, theta = pendulum_trace(0.3, 4.5, 1.0)
    geometry = small_geometry(0.3)
    video, _truth = render(tmp_path, 'images', t, theta, geometry)
    probe = ros_graph.probe
    images = probe.subscribe(IMAGE_TOPIC, Image, IMAGE_QOS)
    probe.subscribe(qos.TRACKED_ANGLE_TOPIC, TrackedAngle, qos.STATE_QOS)
    start_vision(ros_graph, video, geometry, publish_image=True, realtime=True,
                 playback_speed=2.0, wait_for_subscribers=1)
    probe.wait_for_messages(IMAGE_TOPIC, 5, timeout_s=30)
    image = images[0]
    assert (image.width, image.height, image.encoding, image.step) == (320, 240, 'bgr8', 960)
    assert len(image.data) == 320 * 240 * 3


def test_thresholds_change_at_runtime_structure_does_not(ros_graph, tmp_path) -> None:
    t, theta = pendulum_trace(0.3, 4.5, 2.0)
    geometry = small_geometry(0.3)
    video, _ = render(tmp_path, 'params', t, theta, geometry)
    probe = ros_graph.probe
    probe.subscribe(qos.TRACKED_ANGLE_TOPIC, TrackedAngle, qos.STATE_QOS)
    # Held before the first frame (nobody counts as 5 subscribers), so it stays up.
    vision = start_vision(ros_graph, video, geometry, wait_for_subscribers=5)
    vision.wait_for_output(r'tracking .*params\.mkv', 30)

    def set_parameter(name, kind, **value):
        request = SetParameters.Request(parameters=[ParameterMsg(
            name=name, value=ParameterValue(type=kind, **value))])
        return probe.call_service(SetParameters, '/vision/set_parameters', request).results[0]

    accepted = set_parameter('min_confidence', ParameterType.PARAMETER_DOUBLE, double_value=0.5)
    assert accepted.successful, accepted.reason
    too_big = set_parameter('min_confidence', ParameterType.PARAMETER_DOUBLE, double_value=2.0)
    assert not too_big.successful and 'min_confidence' in too_big.reason
    structural = set_parameter('detector', ParameterType.PARAMETER_STRING, string_value='hsv')
    assert not structural.successful and 'read-only' in structural.reason.lower()
    vision.stop(signal.SIGINT)
    assert vision.wait_for_exit(10) == 0
    assert 'Traceback' not in vision.output()


@pytest.mark.parametrize('make, message', [
    (lambda tmp: {'video_path': str(tmp / 'none.mkv')}, 'does not exist'),
    (lambda tmp: {'video_path': str(tmp / 'junk.mkv')}, 'not a video FFmpeg decodes|no decodable'),
    (lambda tmp: {'video_path': str(tmp / 'empty.avi')}, r'empty \(0 bytes\)'),
    (lambda tmp: {}, 'video_path is empty'),
    (lambda tmp: {'video_path': str(tmp / 'ok.mkv'), 'min_area_px': -1.0}, 'min_area_px'),
    (lambda tmp: {'video_path': str(tmp / 'ok.mkv'), 'camera_view': 'top'}, 'camera_view'),
])
def test_bad_input_stops_the_node_with_one_line(ros_graph, tmp_path, make, message) -> None:
    (tmp_path / 'junk.mkv').write_bytes(bytes(range(256)) * 20)
    (tmp_path / 'empty.avi').touch()
    t, theta = pendulum_trace(0.2, 4.5, 0.3)
    render_video(tmp_path / 'ok.mkv', t, theta, small_geometry(0.2))
    values = {'pivot_u_px': 160.0, 'pivot_v_px': 20.0, **make(tmp_path)}
    vision = ros_graph.start('slung_vision', 'vision', parameters=values)
    assert vision.wait_for_exit(30) == 2
    output = vision.output()
    assert 'Traceback' not in output
    errors = [line for line in output.splitlines() if line.startswith('[ERROR]')]
    assert len(errors) == 1
    assert re.search(message, errors[0]), output
