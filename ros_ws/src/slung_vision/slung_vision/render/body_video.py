"""Render a pose trace to a video of the 3-D box, with its ground truth and camera beside it.

Pure numpy/OpenCV; no rclpy. Frame k is at ``trace.time_s[0] + k / fps`` (as the 2-D
path's :func:`~slung_vision.render.planar.frame_times_s`), written with the 2-D path's
writer (:func:`slung_vision.video.open_writer`: .mkv FFV1, .avi MJPG, .mp4 mp4v).
Beside ``<video>`` go ``<video>_truth.csv`` (:data:`BODY_TRUTH_COLUMNS`, one row a
frame, times relative to the first frame), ``<video>_camera_truth.yaml`` (the true
intrinsics, :func:`slung_vision.camera.camera_file.write_camera_file`, ROS layout: what
a calibration should find) and ``<video>_pose.yaml``, the pose configuration that
tracks the video (:mod:`slung_vision.pose.config`): the camera's place in the tunnel
(``position_m``, ``look_at_m``, ``up``), the marker layout, the sling, and
``camera_file: <video>_camera.yaml``, the file a calibration of this camera writes
(``slung-calibrate``), as at a tunnel: the truth is not what the tracker is given.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml

from slung_vision.camera.camera_file import write_camera_file
from slung_vision.camera.model import CameraPose
from slung_vision.errors import SlungVisionError
from slung_vision.pose.kinematics import BoxPose
from slung_vision.render.body import BodyRenderer, BodyScene
from slung_vision.render.effects3d import CLEAN_BODY_EFFECTS, BodyEffects, EffectsRenderer
from slung_vision.render.planar import frame_times_s
from slung_vision.render.pose_trace import PoseTrace
from slung_vision.video import open_writer

#: The columns of a 3-D render's truth CSV, in order.
BODY_TRUTH_COLUMNS: tuple[str, ...] = ('frame_index', 'time_s', 'swing_angle_rad',
                                       'pitch_angle_rad', 'yaw_angle_rad', 'centre_u_px',
                                       'centre_v_px', 'markers_visible')


class BodyTruthRow(NamedTuple):
    """The truth of one frame: pose at the frame time, projected box centre [px] in the
    frame's (possibly shaken) camera, and the ids of the markers facing it in view."""

    frame_index: int
    time_s: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    centre_u_px: float
    centre_v_px: float
    markers_visible: tuple[int, ...]


@dataclass(frozen=True)
class BodyVideoFiles:
    """The files a 3-D render wrote."""

    video: Path
    truth: Path
    camera_truth: Path
    pose_file: Path


def _beside(video_path: str | Path, tail: str) -> Path:
    video = Path(video_path)
    return video.with_name(f'{video.stem}{tail}')


def body_truth_path_for(video_path: str | Path) -> Path:
    """``<video stem>_truth.csv`` beside the video."""
    return _beside(video_path, '_truth.csv')


def camera_truth_path_for(video_path: str | Path) -> Path:
    """``<video stem>_camera_truth.yaml`` beside the video: the true intrinsics."""
    return _beside(video_path, '_camera_truth.yaml')


def calibrated_camera_path_for(video_path: str | Path) -> Path:
    """``<video stem>_camera.yaml``: where the pose file expects the calibrated camera."""
    return _beside(video_path, '_camera.yaml')


def pose_file_path_for(video_path: str | Path) -> Path:
    """``<video stem>_pose.yaml`` beside the video: the pose configuration."""
    return _beside(video_path, '_pose.yaml')


def write_body_truth_csv(path: str | Path, rows: list[BodyTruthRow]) -> None:
    """Write the truth, one row a frame; marker ids space-separated."""
    with Path(path).open('w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(BODY_TRUTH_COLUMNS)
        for row in rows:
            writer.writerow([row.frame_index, repr(row.time_s), repr(row.roll_rad),
                             repr(row.pitch_rad), repr(row.yaw_rad), repr(row.centre_u_px),
                             repr(row.centre_v_px),
                             ' '.join(str(i) for i in row.markers_visible)])


def read_body_truth_csv(path: str | Path) -> list[BodyTruthRow]:
    """Read a truth CSV written by :func:`write_body_truth_csv`."""
    truth_path = Path(path)
    if not truth_path.is_file():
        raise SlungVisionError(f'truth file {str(truth_path)!r} does not exist')
    with truth_path.open(newline='') as stream:
        reader = csv.DictReader(stream)
        missing = [c for c in BODY_TRUTH_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise SlungVisionError(f'truth file {str(truth_path)!r} has no column(s) {missing}')
        try:
            rows = [BodyTruthRow(int(r['frame_index']), float(r['time_s']),
                                 float(r['swing_angle_rad']), float(r['pitch_angle_rad']),
                                 float(r['yaw_angle_rad']), float(r['centre_u_px']),
                                 float(r['centre_v_px']),
                                 tuple(int(i) for i in r['markers_visible'].split()))
                    for r in reader]
        except (TypeError, ValueError) as error:
            raise SlungVisionError(f'truth file {str(truth_path)!r}: bad value '
                                   f'({error})') from None
    return rows


def camera_pose_mapping(camera_pose: CameraPose, target_m: np.ndarray) -> dict[str, list[float]]:
    """The camera's place as ``position_m``, ``look_at_m`` (``target_m``) and ``up``
    (tunnel frame): ``CameraPose.look_at`` of them gives ``camera_pose`` back."""
    forward = camera_pose.rotation[2]
    position = camera_pose.position_m
    target = np.asarray(target_m, dtype=float)
    along = float((target - position) @ forward)
    if not along > 0.0:
        raise SlungVisionError('the camera target must lie in front of the camera')
    look_at = position + along * forward
    up = -camera_pose.rotation[1]
    return {'position_m': [float(v) for v in position],
            'look_at_m': [float(v) for v in look_at],
            'up': [float(v) + 0.0 for v in up]}


def write_pose_file(path: str | Path, video_path: str | Path, scene: BodyScene,
                    layout_path: Path | None) -> None:
    """The pose configuration that tracks this render (module docstring): markers when
    the box carries them, else the silhouette's method for the view (planform from
    above or below, the apparent width along the axis)."""
    place = camera_pose_mapping(scene.camera_pose,
                                np.array([0.0, 0.0, -scene.centre_distance_m]))
    data: dict[str, object] = {}
    if scene.layout is not None and layout_path is not None:
        data['method'] = 'markers'
    else:
        forward = scene.camera_pose.rotation[2]
        data['method'] = 'planform' if abs(forward[2]) > abs(forward[0]) else 'axial_width'
    data['camera_file'] = calibrated_camera_path_for(video_path).name
    data['camera_pose'] = place
    if data['method'] == 'markers':
        data['marker_layout'] = str(Path(layout_path).resolve()) if layout_path else ''
    else:
        data['box_m'] = [scene.box_length_m, scene.box_width_m, scene.box_height_m]
    data['centre_distance_m'] = scene.centre_distance_m
    Path(path).write_text(
        '# The pose configuration of this render (slung-track --pose-file, the vision\n'
        '# node\'s pose_file). camera_file is the calibrated camera: make it with\n'
        f'# slung-calibrate (the true one is {camera_truth_path_for(video_path).name}).\n'
        + yaml.safe_dump(data, sort_keys=False, default_flow_style=None))


def render_body_video(video_path: str | Path, trace: PoseTrace, scene: BodyScene,
                      effects: BodyEffects = CLEAN_BODY_EFFECTS, fps: float = 30.0,
                      quality: int = 95, side_files: BodyVideoFiles | None = None,
                      layout_path: Path | None = None) -> BodyVideoFiles:
    """Render ``trace`` seen in ``scene`` to ``video_path`` and write the truth, the
    true camera and the pose file beside it (see the module docstring), or where
    ``side_files`` says (a tool writing under temporary names passes them; their
    ``video`` is the final name, which the pose file's camera file is named after).
    ``layout_path`` is the marker layout's file, for the pose file.

    The truth's angles are the trace at the frame times (the middle of the exposure);
    its centre is the box centre's projection in the frame's camera.
    """
    times = frame_times_s(trace.time_s, fps)
    if times.size < 1 or not math.isfinite(float(times[-1])):
        raise SlungVisionError('the pose trace gives no frames')
    renderer = BodyRenderer(scene)
    frames = EffectsRenderer(renderer, effects)
    width, height = scene.intrinsics.width_px, scene.intrinsics.height_px
    writer = open_writer(video_path, fps, width, height, quality)
    rows: list[BodyTruthRow] = []
    try:
        for index, t in enumerate(times):
            made = frames.frame(trace.pose_at, index, float(t), 1.0 / fps)
            writer.write(made.image)
            pose: BoxPose = trace.pose_at(float(t))
            u, v = renderer.box_centre_px(pose, made.camera_pose)
            rows.append(BodyTruthRow(index, float(t - times[0]), pose.roll_rad,
                                     pose.pitch_rad, pose.yaw_rad, u, v,
                                     renderer.visible_marker_ids(pose, made.camera_pose)))
    finally:
        writer.release()
    files = BodyVideoFiles(Path(video_path), body_truth_path_for(video_path),
                           camera_truth_path_for(video_path), pose_file_path_for(video_path))
    if side_files is not None:
        files = BodyVideoFiles(Path(video_path), side_files.truth, side_files.camera_truth,
                               side_files.pose_file)
    write_body_truth_csv(files.truth, rows)
    write_camera_file(files.camera_truth, scene.intrinsics, camera_name='render_truth')
    # Named after the video the user gave (side files may be temporary names).
    named = Path(video_path) if side_files is None else side_files.video
    write_pose_file(files.pose_file, named, scene, layout_path)
    return files
