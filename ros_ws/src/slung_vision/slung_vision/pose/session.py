"""One video tracked for the load's pose: what the node and ``slung-track --pose-file``
share.

Pure numpy/OpenCV; no rclpy. :class:`PoseTrackingSession` reads the pose
configuration (:mod:`.config`), runs its estimator on every frame and, when the
estimator does not measure the swing (the axial camera's apparent width), the swing
tracker (:class:`~slung_vision.session.TrackingSession`) beside it. Each frame gives a
:class:`PoseFrame`: the swing measurement in the tracker's form (so the swing-only
readers keep working) and the pose. :class:`PoseRates` differences the angles for
LoadState, and :func:`write_pose_csv` writes the track with its pose columns.
"""
from __future__ import annotations

import csv
import json
import math
from collections import Counter
from collections.abc import Generator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import project_points
from slung_vision.errors import SlungVisionError
from slung_vision.pose.base import PoseEstimator, PoseMeasurement, PoseStatus, YawAmbiguity
from slung_vision.pose.config import PoseConfig, build_estimator, read_pose_config
from slung_vision.pose.kinematics import BoxPose, box_centre_m
from slung_vision.quality import QualityReport
from slung_vision.session import SwingRates, TrackingSession
from slung_vision.tracking import MEASUREMENT_COLUMNS, FrameMeasurement
from slung_vision.video import Frame, VideoInfo, iter_frames, probe_video

#: The pose columns a ``slung-track --pose-file`` CSV adds after the swing tracker's.
POSE_COLUMNS: tuple[str, ...] = ('yaw_angle_rad', 'pitch_angle_rad', 'yaw_ambiguity',
                                 'pose_status', 'reprojection_error_px', 'markers_used')


class PoseFrame(NamedTuple):
    """One frame: the swing in the tracker's form and the pose."""

    measurement: FrameMeasurement
    pose: PoseMeasurement


class PoseState(NamedTuple):
    """A frame's angles and their rates by finite differences, for LoadState [rad, rad/s]."""

    frame_index: int
    time_s: float
    swing_angle_rad: float
    swing_rate_rad_s: float
    yaw_angle_rad: float
    yaw_rate_rad_s: float
    pitch_angle_rad: float
    pitch_rate_rad_s: float


class PoseRates:
    """Per-frame angles with their rates, one frame late (as :class:`SwingRates`, whose
    rule each angle follows). The yaw is differenced unwrapped: by whole turns when it is
    unambiguous, by half turns when it is known modulo a half turn; a folded magnitude
    is differenced as it is (its rate is wrong in sign past a fold, and so NaN there)."""

    def __init__(self, ambiguity: YawAmbiguity) -> None:
        self._ambiguity = ambiguity
        self._swing = SwingRates()
        self._yaw = SwingRates()
        self._pitch = SwingRates()
        self._yaw_period = {YawAmbiguity.UNAMBIGUOUS: 2.0 * math.pi,
                            YawAmbiguity.MODULO_HALF_TURN: math.pi}.get(ambiguity)
        self._last_unwrapped = math.nan
        self._reported: list[float] = []

    def _unwrap(self, yaw_rad: float) -> float:
        if self._yaw_period is None or not math.isfinite(yaw_rad):
            return yaw_rad
        if math.isfinite(self._last_unwrapped):
            turns = round((self._last_unwrapped - yaw_rad) / self._yaw_period)
            yaw_rad += turns * self._yaw_period
        self._last_unwrapped = yaw_rad
        return yaw_rad

    def push(self, frame: PoseFrame) -> PoseState | None:
        """Add a frame; return the state of the frame before, if any."""
        m, pose = frame.measurement, frame.pose
        self._reported = [*self._reported, pose.yaw_rad][-3:]
        swing = self._swing.push(m.frame_index, m.time_s, m.swing_angle_rad)
        yaw = self._yaw.push(m.frame_index, m.time_s, self._unwrap(pose.yaw_rad))
        pitch = self._pitch.push(m.frame_index, m.time_s, pose.pitch_rad)
        if swing is None or yaw is None or pitch is None:
            return None
        return self._state(swing, yaw, pitch, self._reported[-2])

    def flush(self) -> PoseState | None:
        """The state of the last frame pushed."""
        swing, yaw, pitch = self._swing.flush(), self._yaw.flush(), self._pitch.flush()
        if swing is None or yaw is None or pitch is None:
            return None
        return self._state(swing, yaw, pitch, self._reported[-1])

    def _state(self, swing: Any, yaw: Any, pitch: Any, reported_yaw: float) -> PoseState:
        # The state carries the yaw as measured (in its interval), the rate unwrapped.
        return PoseState(swing.frame_index, swing.time_s, swing.swing_angle_rad,
                         swing.swing_rate_rad_s, reported_yaw, yaw.swing_rate_rad_s,
                         pitch.swing_angle_rad, pitch.swing_rate_rad_s)


@dataclass(frozen=True)
class PoseReport:
    """What a pose run gave: frames, poses, why the others have none.

    Attributes
    ----------
    method : str
        The configuration's method.
    frames, posed : int
        Frames processed, frames with a pose [-].
    lost_by_status : dict
        Frames without a pose, by status name.
    reasons : dict
        The distinct reasons given, with how many frames each.
    reprojection_error_px : dict
        p50, p95 and max of the frames with a marker pose [px] (NaN without).
    yaw_ambiguity : str
        What the yaws can say.
    delay_frames : float
        The pose filter's delay [frames].
    swing : QualityReport or None
        The swing tracker's report, when it ran beside the estimator.
    """

    method: str
    frames: int
    posed: int
    lost_by_status: dict[str, int]
    reasons: dict[str, int]
    reprojection_error_px: dict[str, float]
    yaw_ambiguity: str
    delay_frames: float
    swing: QualityReport | None

    @property
    def lost_fraction(self) -> float:
        """Frames without a pose over frames [-]."""
        return (self.frames - self.posed) / self.frames if self.frames else math.nan

    def as_dict(self) -> dict[str, Any]:
        """The report for JSON (NaN as null)."""
        def clean(value: float) -> float | None:
            return value if math.isfinite(value) else None
        return {
            'method': self.method, 'frames': self.frames, 'posed': self.posed,
            'lost_fraction': clean(self.lost_fraction),
            'lost_by_status': self.lost_by_status, 'reasons': self.reasons,
            'reprojection_error_px': {k: clean(v) for k, v in
                                      self.reprojection_error_px.items()},
            'yaw_ambiguity': self.yaw_ambiguity, 'delay_frames': self.delay_frames,
            'swing': self.swing.as_dict() if self.swing is not None else None,
        }

    def lines(self) -> list[str]:
        """The report in a few lines for a terminal."""
        errors = self.reprojection_error_px
        head = f'pose ({self.method}, yaw {self.yaw_ambiguity.lower()}): '
        if not self.frames:
            return [head + 'no frames']
        lines = [head + f'{self.posed} of {self.frames} frames posed '
                 f'({100.0 * self.lost_fraction:.1f} % without)']
        if math.isfinite(errors['max']):
            lines.append(f'reprojection error p50 {errors["p50"]:.3f} px, p95 '
                         f'{errors["p95"]:.3f} px, max {errors["max"]:.3f} px')
        lines.extend(f'{count} frames: {reason}' for reason, count in
                     sorted(self.reasons.items(), key=lambda item: -item[1])[:5])
        if self.delay_frames:
            lines.append(f'pose filter delay {self.delay_frames:g} frames')
        return lines


class PoseTrackingSession:
    """Track one video's pose with the configuration ``values['pose_file']`` names.

    Parameters
    ----------
    video_path : str or Path
        The video.
    values : mapping
        The vision parameters (see :mod:`slung_vision.params`); ``pose_file`` must be
        set. The others matter only when the swing tracker runs beside the estimator.
    """

    def __init__(self, video_path: str | Path, values: Mapping[str, Any]) -> None:
        # As the swing tracker (TrackingSession): OpenCV's thread pool gains nothing on
        # the marker estimator's window of the frame (bench/bench_vision.py's pose rows:
        # as fast or faster on one thread) while the other core decodes (prefetch).
        cv2.setNumThreads(1)
        self.video_path = Path(video_path)
        self.values = dict(values)
        pose_file = str(self.values.get('pose_file', ''))
        if not pose_file:
            raise SlungVisionError('a pose session needs pose_file (the pose configuration)')
        self.info: VideoInfo = probe_video(self.video_path)
        self.pose_config: PoseConfig = read_pose_config(pose_file)
        intrinsics = self.pose_config.intrinsics
        if (intrinsics.width_px, intrinsics.height_px) != (self.info.width_px,
                                                           self.info.height_px):
            raise SlungVisionError(
                f'the camera file is for {intrinsics.width_px}x{intrinsics.height_px} px '
                f'frames, the video {self.video_path.name} has {self.info.width_px}x'
                f'{self.info.height_px}: calibrate this camera at this size')
        self.estimator: PoseEstimator = build_estimator(self.pose_config)
        #: The swing tracker, when the estimator does not measure the swing.
        self.swing_session: TrackingSession | None = None
        if not self.estimator.measures_swing:
            self.swing_session = TrackingSession(self.video_path, self.values)
        fps = self.info.fps if math.isfinite(self.info.fps) \
            else float(self.values.get('fps_fallback', 0.0))
        if not (math.isfinite(fps) and fps > 0.0):
            raise SlungVisionError(
                f'video file {str(self.video_path)!r} declares no frame rate; set fps_fallback')
        self.fps = fps
        self.detector_name = f'pose: {self.pose_config.method}'
        self._poses: list[PoseMeasurement] = []

    def frames(self, prefetch: int = 0) -> Generator[Frame, None, None]:
        """The video's frames with their times (start time added)."""
        return iter_frames(self.video_path, float(self.values.get('start_time_s', 0.0)),
                           self.fps, prefetch)

    def process(self, frame: Frame) -> PoseFrame:
        """Measure one frame's pose (and its swing)."""
        pose = self.estimator.measure(frame.image, frame.index)
        if pose.yaw_ambiguity is not self.estimator.yaw_ambiguity:
            # A lost frame says what the estimator's yaws mean too (its yaw is NaN).
            pose = pose._replace(yaw_ambiguity=self.estimator.yaw_ambiguity)
        self._poses.append(pose)
        if self.swing_session is not None:
            measurement = self.swing_session.process(frame)
        else:
            measurement = self._swing_from_pose(frame, pose)
        return PoseFrame(measurement, pose)

    def _swing_from_pose(self, frame: Frame, pose: PoseMeasurement) -> FrameMeasurement:
        if pose.status is not PoseStatus.OK or not math.isfinite(pose.roll_rad):
            return FrameMeasurement.lost_frame(frame.index, frame.time_s)
        pitch = pose.pitch_rad if math.isfinite(pose.pitch_rad) else 0.0
        centre = box_centre_m(BoxPose(pose.roll_rad, pitch, 0.0),
                              self.pose_config.centre_distance_m)
        u, v = project_points(centre[None, :], self.pose_config.intrinsics,
                              self.pose_config.camera_pose)[0]
        return FrameMeasurement(frame.index, frame.time_s, pose.roll_rad, pose.pitch_rad,
                                float(u), float(v), 1.0, math.nan)

    def run(self, prefetch: int = 4) -> list[PoseFrame]:
        """Measure every frame, in frame order."""
        try:
            frames = [self.process(frame) for frame in self.frames(prefetch)]
        finally:
            self.close()
        self.finish(len(frames))
        return frames

    def finish(self, frames_decoded: int, reached_end: bool = True) -> None:
        """The end of the run (the swing tracker's last checks)."""
        if self.swing_session is not None:
            self.swing_session.finish(frames_decoded, reached_end)

    def close(self) -> None:
        """Finish the swing tracker's annotated video, if any."""
        if self.swing_session is not None:
            self.swing_session.close()

    def report(self) -> PoseReport:
        """The pose report of the frames processed so far."""
        poses = self._poses
        lost = Counter(p.status.name for p in poses if p.status is not PoseStatus.OK)
        reasons = Counter(p.reason for p in poses if p.status is not PoseStatus.OK)
        errors = np.array([p.reprojection_error_px for p in poses
                           if p.status is PoseStatus.OK and math.isfinite(p.reprojection_error_px)])
        spread = ({'p50': float(np.percentile(errors, 50)), 'p95': float(np.percentile(errors, 95)),
                   'max': float(errors.max())} if errors.size
                  else {'p50': math.nan, 'p95': math.nan, 'max': math.nan})
        return PoseReport(self.pose_config.method, len(poses),
                          sum(1 for p in poses if p.status is PoseStatus.OK), dict(lost),
                          dict(reasons), spread, self.estimator.yaw_ambiguity.name,
                          float(self.estimator.delay_frames),
                          self.swing_session.report() if self.swing_session is not None
                          else None)


def write_pose_csv(path: str | Path, frames: Sequence[PoseFrame]) -> None:
    """The track with its pose columns: the swing tracker's columns, then POSE_COLUMNS."""
    with open(path, 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow((*MEASUREMENT_COLUMNS, *POSE_COLUMNS))
        for m, pose in frames:
            writer.writerow((m.frame_index, repr(m.time_s), repr(m.swing_angle_rad),
                             repr(m.trailing_angle_rad), repr(m.centroid_u_px),
                             repr(m.centroid_v_px), repr(m.confidence), repr(m.area_px),
                             int(m.occluded), repr(m.predicted_angle_rad),
                             repr(pose.yaw_rad), repr(pose.pitch_rad),
                             int(pose.yaw_ambiguity), int(pose.status),
                             repr(pose.reprojection_error_px), pose.markers_used))


def write_pose_report_json(path: str | Path, report: PoseReport, video: str | Path) -> None:
    """The pose report as JSON, with the video it is about."""
    Path(path).write_text(json.dumps({'video': str(video), **report.as_dict()}, indent=2)
                          + '\n')
