"""Tracking throughput against bare decoding of the same file, side by side in one run.

Usage::

    source env.sh && python bench/bench_vision.py                # with rclpy publishing
    PYTHONPATH=ros_ws/src/slung_vision:ros_ws/src/slung_sim .venv/bin/python \
        bench/bench_vision.py --no-publish                      # no ROS: fields only

For each resolution (640x480 and 1280x720) and codec (MJPG in .avi at quality 95,
mp4v in .mp4) it renders a noisy swing seen by a hand-held camera (sensor noise 4 grey
levels, motion blur 0.5, 20 clutter shapes, texture 6, a shake of 5 px and 0.3 deg),
then alternates, ``--repeats`` times each:

* bare: ``cv2.VideoCapture.read()`` in a loop over the file, nothing else;
* tracked, stabilisation off and on: the vision pipeline as fast as possible
  (``realtime: false``) with the default ``detector: auto``: decoding with prefetch,
  (with ``stabilise: true``, the camera's motion of each frame), :meth:`FrameTracker.analyse`,
  the quality watch, the LoadState fields (SwingRates) and the messages. By default
  TrackedAngle and LoadState are built and published by an rclpy node (the node's own
  publishing code, :mod:`slung_vision.nodes.vision_node`);
  with ``--no-publish`` they are built as plain tuples.

It reports frames per second (best of the repeats) and the ratios tracked / bare; the
targets are >= 0.8 with stabilisation off and >= 0.5 with it on (issue 24). The ratios
are of the frame loop; the column ``with setup`` also counts the session's start (the
survey of sampled frames, the stabiliser's check and the choice of detector, with
stabilisation on), which a long video amortises. ``--only 640x480.avi`` runs one case.

The pose rows (issue 21; ``--pose-only`` runs them alone, ``--no-pose`` skips them):
a free-yaw run of the 3-D box with the CONEX markers (``config/markers/conex.yaml``)
at 640 x 480, seen by the axial camera at 1 m, 10 s at 30 fps, rendered as
``slung-render out --camera-view axial --yaw free --duration-s 10`` does, clean (the
render's defaults) and with sensor noise 4 and motion blur 0.5 (the swing rows'
effects), in .mkv (FFV1, the render's lossless default) and the swing rows' codecs; the
render's true camera is copied to ``<stem>_camera.yaml``, the camera its pose file
names. It alternates bare decoding (as above) with ``PoseTrackingSession(video,
{'pose_file': ...}).run()`` (``slung-track --pose-file``: decoding with prefetch, the
marker estimator, the swing from the pose) and reports frames per second of both,
the ratio (target >= 0.8) and the accuracy against the render's truth CSV: frames
posed, and the RMS errors of yaw, swing and pitch [deg], so that speed is never bought
with accuracy. The machine's load average is printed with the figures.
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from slung_vision.pose.base import PoseStatus
from slung_vision.pose.session import PoseFrame, PoseTrackingSession
from slung_vision.render.body_video import (
    calibrated_camera_path_for,
    camera_truth_path_for,
    pose_file_path_for,
    read_body_truth_csv,
)
from slung_vision.render.planar import RenderEffects, render_video, scene_geometry_for
from slung_vision.session import SwingRates, TrackingSession
from slung_vision.tools.render_body_cli import build_body_parser, run_body
from slung_vision.tracking import FrameMeasurement

RESOLUTIONS = ((640, 480), (1280, 720))
CODECS = (('.avi', 'MJPG q95'), ('.mp4', 'mp4v'))
TARGET_RATIO = 0.8
TARGET_RATIO_STABILISED = 0.5
POSE_SIZE = (640, 480)
POSE_CODECS = (('.mkv', 'FFV1'), *CODECS)
#: The pose videos' looks: slung-render's options after the defaults.
POSE_LOOKS = (('clean', ()), ('noisy', ('--noise-std', '4', '--motion-blur', '0.5')))
POSE_DURATION_S = 10.0


def make_video(directory: Path, width: int, height: int, suffix: str,
               frames: int) -> tuple[Path, dict[str, float]]:
    """Render a noisy swing; returns the video and the tracker parameters that fit it."""
    fps = 30.0
    t = np.arange(0.0, frames / fps + 0.1, 1e-3)
    theta = math.radians(20.0) * np.cos(4.51 * t) * np.exp(0.01 * t)
    geometry = scene_geometry_for(width, height, 0.472382, 0.16626, 0.16626,
                                  float(np.max(np.abs(theta))))
    video = directory / f'bench_shake_{width}x{height}_{frames}{suffix}'
    values = {'pivot_u_px': geometry.pivot_u_px, 'pivot_v_px': geometry.pivot_v_px}
    if video.exists():
        return video, values
    effects = RenderEffects(noise_std=4.0, exposure_fraction=0.5, clutter_count=20,
                            texture_std=6.0, shake_px=5.0, shake_rotation_deg=0.3, seed=1)
    render_video(video, t[t <= (frames - 1) / fps + 1e-9], theta[t <= (frames - 1) / fps + 1e-9],
                 geometry, effects, fps, quality=95)
    return video, values


def bare_decode_fps(video: Path) -> float:
    capture = cv2.VideoCapture(str(video))
    count = 0
    start = time.perf_counter()
    while True:
        ok, _ = capture.read()
        if not ok:
            break
        count += 1
    elapsed = time.perf_counter() - start
    capture.release()
    return count / elapsed


def make_pose_video(directory: Path, look: str, options: tuple[str, ...],
                    suffix: str) -> tuple[Path, Path, Path]:
    """Render the free-yaw marker run (or reuse it); returns the video, its pose file
    and its truth CSV, with the true camera copied where the pose file expects the
    calibrated one."""
    width, height = POSE_SIZE
    video = directory / f'bench_pose_{look}_{width}x{height}{suffix}'
    truth = video.with_name(f'{video.stem}_truth.csv')
    if not (video.exists() and truth.exists() and pose_file_path_for(video).exists()):
        arguments = build_body_parser().parse_args(
            [str(video), '--force', '--camera-view', 'axial', '--yaw', 'free',
             '--duration-s', f'{POSE_DURATION_S:g}', '--width', str(width),
             '--height', str(height), *options])
        run_body(arguments)
    shutil.copyfile(camera_truth_path_for(video), calibrated_camera_path_for(video))
    return video, pose_file_path_for(video), truth


def pose_tracked(video: Path, pose_file: Path) -> tuple[float, list[PoseFrame]]:
    """Frames per second of ``PoseTrackingSession.run()`` (its decoding with prefetch
    included, the session's start not), and the frames."""
    session = PoseTrackingSession(video, {'pose_file': str(pose_file)})
    start = time.perf_counter()
    frames = session.run()
    elapsed = time.perf_counter() - start
    return len(frames) / elapsed, frames


def pose_accuracy(frames: list[PoseFrame], truth_csv: Path) -> str:
    """Frames posed and the RMS errors against the truth [deg], as a column."""
    truth = read_body_truth_csv(truth_csv)
    if len(truth) != len(frames):
        raise SystemExit(f'{truth_csv}: {len(truth)} rows for {len(frames)} frames')
    errors = np.array([
        [pose.yaw_rad - row.yaw_rad, pose.roll_rad - row.roll_rad,
         pose.pitch_rad - row.pitch_rad]
        for (_, pose), row in zip(frames, truth) if pose.status is PoseStatus.OK])
    if errors.size == 0:
        return f'0/{len(frames)} posed'
    errors[:, 0] = (errors[:, 0] + math.pi) % (2.0 * math.pi) - math.pi
    rms = np.degrees(np.sqrt(np.mean(errors ** 2, axis=0)))
    return (f'{len(errors)}/{len(frames)} posed, yaw {rms[0]:.3f} swing {rms[1]:.3f} '
            f'pitch {rms[2]:.3f}')


def load_average() -> str:
    """The 1-minute load average, and the cores."""
    return f'load {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores'


def run_pose_rows(directory: Path, repeats: int, only: str | None) -> float:
    """The pose rows; returns the worst ratio."""
    width, height = POSE_SIZE
    print(f'\n{"pose video":<32} {"bare fps":>9} {"pose fps":>9} {"ratio":>6}  '
          f'accuracy, RMS [deg] (best of {repeats})')
    worst = math.inf
    for look, options in POSE_LOOKS:
        for suffix, label in POSE_CODECS:
            if only and only not in (f'{width}x{height}{suffix}', f'{look}{suffix}'):
                continue
            video, pose_file, truth = make_pose_video(directory, look, options, suffix)
            bare, tracked = [], []
            frames: list[PoseFrame] = []
            for _ in range(repeats):
                bare.append(bare_decode_fps(video))
                fps, frames = pose_tracked(video, pose_file)
                tracked.append(fps)
            ratio = max(tracked) / max(bare)
            worst = min(worst, ratio)
            print(f'{width}x{height} {look:<6} {label:<17} {max(bare):9.0f} '
                  f'{max(tracked):9.0f} {ratio:6.2f}  {pose_accuracy(frames, truth)}  '
                  f'({load_average()})')
    verdict = 'met' if worst >= TARGET_RATIO else 'NOT met'
    print(f'pose: worst ratio {worst:.2f}; target >= {TARGET_RATIO}: {verdict}')
    return worst


class TuplePublisher:
    """Stands in for the node's publishing when rclpy is not used: builds the fields."""

    def __init__(self) -> None:
        self.rates = SwingRates()
        self.sent = 0

    def publish(self, measurement: FrameMeasurement) -> None:
        tracked = (measurement.frame_index, measurement.time_s, measurement.swing_angle_rad,
                   measurement.centroid_u_px, measurement.centroid_v_px, measurement.confidence,
                   measurement.trailing_angle_rad)
        state = self.rates.push(measurement.frame_index, measurement.time_s,
                                measurement.swing_angle_rad)
        self.sent += 1 + (state is not None) + 0 * len(tracked)

    def close(self) -> None:
        pass


def tracked_fps(video: Path, values: dict[str, float],
                publisher_factory: Callable[[], Any],
                stabilise: bool) -> tuple[float, float]:
    """Frames per second of the frame loop, and including the session's start."""
    started = time.perf_counter()
    session = TrackingSession(video, {**values, 'calibrate_pivot': False,
                                      'stabilise': stabilise})
    if stabilise and not (session.stabiliser and session.stabiliser.available):
        raise SystemExit(f'{video}: the camera motion is not followed; the bench video '
                         'must have background features')
    setup_s = time.perf_counter() - started
    publisher = publisher_factory()
    count = 0
    start = time.perf_counter()
    for frame in session.frames(prefetch=8):
        publisher.publish(session.process(frame))
        count += 1
    elapsed = time.perf_counter() - start
    session.close()
    publisher.close()
    return count / elapsed, count / (elapsed + setup_s)


def ros_publisher_factory() -> Any:
    """A publisher that uses the vision node's message code and real rclpy publishers."""
    import rclpy

    from slung_vision.nodes.vision_messages import MessagePublisher

    if not rclpy.ok():  # type: ignore[attr-defined]
        rclpy.init()
    return MessagePublisher.standalone('bench_vision')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--frames', type=int, default=600, help='frames per video')
    parser.add_argument('--repeats', type=int, default=5, help='alternating runs of each kind')
    parser.add_argument('--no-publish', dest='publish', action='store_false',
                        help='build the message fields only, without rclpy (default: publish)')
    parser.add_argument('--keep', metavar='DIR',
                        help='render into DIR (and reuse videos found there)')
    parser.add_argument('--only', metavar='WxH.suffix',
                        help='run one case, e.g. 640x480.avi (pose rows: also noisy.mkv)')
    rows = parser.add_mutually_exclusive_group()
    rows.add_argument('--pose-only', action='store_true', help='the pose rows alone')
    rows.add_argument('--no-pose', action='store_true', help='the swing rows alone')
    arguments = parser.parse_args()
    factory = ros_publisher_factory if arguments.publish else TuplePublisher
    directory = (Path(arguments.keep) if arguments.keep
                 else Path(tempfile.mkdtemp(prefix='bench_vision_')))
    directory.mkdir(parents=True, exist_ok=True)
    print(f'{load_average()} at the start')
    if arguments.pose_only:
        run_pose_rows(directory, arguments.repeats, arguments.only)
        return 0
    print(f'{"video":<28} {"bare fps":>9} {"off fps":>8} {"ratio":>6} {"on fps":>7} '
          f'{"ratio":>6} {"on, with setup":>14}  (best of {arguments.repeats}; '
          f'publishing: {"rclpy" if arguments.publish else "fields only"})')
    worst = math.inf
    worst_on = math.inf
    for width, height in RESOLUTIONS:
        for suffix, label in CODECS:
            if arguments.only and arguments.only != f'{width}x{height}{suffix}':
                continue
            video, values = make_video(directory, width, height, suffix, arguments.frames)
            bare, tracked, tracked_on, with_setup = [], [], [], []
            for _ in range(arguments.repeats):
                bare.append(bare_decode_fps(video))
                tracked.append(tracked_fps(video, values, factory, False)[0])
                loop_fps, setup_fps = tracked_fps(video, values, factory, True)
                tracked_on.append(loop_fps)
                with_setup.append(setup_fps)
            ratio = max(tracked) / max(bare)
            ratio_on = max(tracked_on) / max(bare)
            worst = min(worst, ratio)
            worst_on = min(worst_on, ratio_on)
            spread = statistics.pstdev(tracked_on) / statistics.mean(tracked_on)
            print(f'{width}x{height} {label:<18} {max(bare):9.0f} {max(tracked):8.0f} '
                  f'{ratio:6.2f} {max(tracked_on):7.0f} {ratio_on:6.2f} '
                  f'{max(with_setup) / max(bare):14.2f}  (on: spread {spread:.0%})')
    verdict = 'met' if worst >= TARGET_RATIO else 'NOT met'
    verdict_on = 'met' if worst_on >= TARGET_RATIO_STABILISED else 'NOT met'
    print(f'stabilisation off: worst ratio {worst:.2f}; target >= {TARGET_RATIO}: {verdict}')
    print(f'stabilisation on: worst ratio {worst_on:.2f}; target >= '
          f'{TARGET_RATIO_STABILISED}: {verdict_on}')
    if not arguments.no_pose:
        run_pose_rows(directory, arguments.repeats, arguments.only)
    return 0


if __name__ == '__main__':
    sys.exit(main())
