"""One video tracked from parameters: what the node and ``slung-track`` share.

Pure numpy/OpenCV; no rclpy. :class:`TrackingSession` checks the video, resolves the
pivot (given or calibrated), surveys where things move (and, with ``detector: auto``,
chooses the detector from it), runs :class:`~slung_vision.tracking.FrameTracker` on
each frame, watches the run's quality (:mod:`slung_vision.quality`) and writes the
optional annotated video; a background detector without an image of the empty view
learns one from the video first. :class:`SwingRates` turns the per-frame
angles into swing rates by finite differences (for ``LoadState``).
"""
from __future__ import annotations

import csv
import json
import math
from collections.abc import Generator, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from slung_vision.autodetect import AutoChoice, choose_detection, survey_motion
from slung_vision.camera.pivot import PivotFit, calibrate_pivot
from slung_vision.errors import SlungVisionError
from slung_vision.params import require_pivot, tracker_config
from slung_vision.quality import QualityReport, TrackQuality
from slung_vision.stabilise import (
    CameraMotion,
    CameraStabiliser,
    MotionRecord,
    align_to_reference,
)
from slung_vision.stabilise.motion import MOTION_COLUMNS
from slung_vision.survey import MotionSurvey
from slung_vision.tracking import (
    MEASUREMENT_COLUMNS,
    REQUIRED_MEASUREMENT_COLUMNS,
    BackgroundDetection,
    FrameMeasurement,
    FrameTracker,
    TrackerConfig,
    annotate,
)
from slung_vision.tracking.occlusion import SwingPredictor
from slung_vision.video import (
    Frame,
    Truncation,
    VideoInfo,
    find_truncation,
    iter_frames,
    learn_background,
    open_writer,
    probe_video,
)


class TrackingSession:
    """Track one video with the given parameter values.

    Parameters
    ----------
    video_path : str or Path
        The video (any container FFmpeg decodes); checked at once by decoding it.
    values : mapping
        Parameter values by name (see :mod:`slung_vision.params`); missing ones take
        their defaults.

    Attributes
    ----------
    info : VideoInfo
        What the video declares.
    config : TrackerConfig
        The tracker's configuration, with the pivot resolved.
    pivot_fit : PivotFit or None
        The calibration, when the pivot was calibrated.
    """

    def __init__(self, video_path: str | Path, values: Mapping[str, Any]) -> None:
        # OpenCV's thread pool costs more than it gains on the tracker's small windows
        # (a 55x55 connected-components call: 16 us on one thread, 59 us on two); the
        # other core decodes the next frames (iter_frames' prefetch).
        cv2.setNumThreads(1)
        self.video_path = Path(video_path)
        self.values = dict(values)
        self.info: VideoInfo = probe_video(self.video_path)
        require_pivot(self.values)
        config: TrackerConfig = tracker_config(self.values)
        #: Follows the camera against the first frame (None with ``stabilise: false``).
        self.stabiliser: CameraStabiliser | None = None
        if self.values.get('stabilise', True):
            first = next(iter_frames(self.video_path, fps_fallback=1.0))
            self.stabiliser = CameraStabiliser(first.image)
        self.survey: MotionSurvey = survey_motion(self.video_path, config.min_area_px,
                                                  pivot_u_px=config.pivot_u_px,
                                                  pivot_v_px=config.pivot_v_px,
                                                  stabiliser=self.stabiliser)
        following = self.stabiliser is not None and self.stabiliser.available
        self.auto_choice: AutoChoice | None = None
        detector = str(self.values.get('detector', 'auto'))
        if detector == 'auto':
            self.auto_choice = choose_detection(self.survey, config)
            config = replace(config, detection=self.auto_choice.detection)
            if config.pivot_known and not config.expected_radius_px:
                config = replace(config, expected_radius_px=self.auto_choice.expected_radius_px)
            self.detector_name = f'auto: {self.auto_choice.name}'
            self.detector_reason = self.auto_choice.reason
        else:
            self.detector_name = detector
            self.detector_reason = 'given by the detector parameter'
        if (isinstance(config.detection, BackgroundDetection)
                and not config.detection.background_path):
            self._restart_motion()
            learned = learn_background(self.video_path,
                                       int(self.values.get('background_frames', 60)),
                                       self._aligned if following else None,
                                       config.detection.empty_view_percentile)
            config = replace(config, detection=replace(config.detection, background_image=learned))
        self.pivot_fit: PivotFit | None = None
        if self.values.get('calibrate_pivot', False):
            self._restart_motion()
            self.pivot_fit = calibrate_pivot(self.video_path, config,
                                             int(self.values.get('calibration_frames', 0)),
                                             camera=self._motion if following else None)
            config = config.with_pivot(self.pivot_fit.pivot_u_px, self.pivot_fit.pivot_v_px)
        self.config = config
        self.tracker = FrameTracker(config)
        fps = self.info.fps if math.isfinite(self.info.fps) \
            else float(self.values.get('fps_fallback', 0.0))
        if not (math.isfinite(fps) and fps > 0.0):
            raise SlungVisionError(
                f'video file {str(self.video_path)!r} declares no frame rate; set fps_fallback')
        self.fps = fps
        self._restart_motion()
        self.quality = TrackQuality(self.survey, round(
            float(self.values.get('static_window_s', 5.0)) * fps))
        if self.stabiliser is not None and not self.stabiliser.available:
            self.quality.camera_unavailable = self.stabiliser.unavailable_reason
        #: The camera's motion of each frame processed (empty when not followed).
        self.motion_records: list[MotionRecord] = []
        #: Marks the frames without the load occluded while the swing predicts it.
        self.occlusion = SwingPredictor(config.camera_view, self._in_view)
        self.truncation: Truncation | None = None
        self._writer = None
        annotate_path = str(self.values.get('annotate_path', ''))
        if annotate_path:
            self._writer = open_writer(annotate_path, fps, self.info.width_px, self.info.height_px)

    def frames(self, prefetch: int = 0) -> Generator[Frame, None, None]:
        """The video's frames with their times (start time added)."""
        return iter_frames(self.video_path, float(self.values.get('start_time_s', 0.0)),
                           self.fps, prefetch)

    def _in_view(self, angle_rad: float) -> bool:
        """Whether the load at this angle (on the tracker's radius) is wholly in the frame."""
        config, tracker = self.config, self.tracker
        radius, area = tracker.reference_radius_px, tracker.reference_area_px
        if not (config.pivot_known and math.isfinite(radius) and math.isfinite(area)):
            return False
        half = 0.75 * math.sqrt(area)   # half a diagonal, about
        u = config.pivot_u_px + config.angle_sign * radius * math.sin(angle_rad)
        v = config.pivot_v_px + radius * math.cos(angle_rad)
        return half <= u <= self.info.width_px - 1 - half \
            and half <= v <= self.info.height_px - 1 - half

    def _restart_motion(self) -> None:
        """Before a pass over the video from its first frame: forget the last motion."""
        if self.stabiliser is not None:
            self.stabiliser.reset()

    def _motion(self, frame: Frame) -> CameraMotion | None:
        """The camera's motion of a frame (frames in order), or None when not followed."""
        if self.stabiliser is None or not self.stabiliser.available:
            return None
        return self.stabiliser.estimate(frame.image)

    def _aligned(self, frame: Frame) -> np.ndarray:
        """A frame warped into the first frame's coordinates (frames in order)."""
        motion = self._motion(frame)
        return frame.image if motion is None else align_to_reference(frame.image, motion)

    def process(self, frame: Frame) -> FrameMeasurement:
        """Measure one frame (and write its annotated copy when asked).

        With the camera followed, the measurement is in the first frame's coordinates;
        a frame whose camera motion cannot be estimated is lost (its angle would carry
        the unknown motion).
        """
        motion = self._motion(frame)
        if motion is not None and self.stabiliser is not None:
            record = self.stabiliser.record(frame.index, motion)
            self.motion_records.append(record)
            self.quality.observe_camera(record)
        if motion is not None and not motion.estimated:
            measurement = FrameMeasurement.lost_frame(frame.index, frame.time_s)
            measurement = self.quality.observe(measurement)
        else:
            measurement = self.tracker.analyse(frame.image, frame.index, frame.time_s, motion)
            measurement = self.occlusion.filter(measurement)
            measurement = self.quality.observe(measurement, self.tracker.candidate_at_edge)
        self.quality.gate_refused = self.occlusion.refused
        if self._writer is not None:
            self._writer.write(annotate(frame.image, measurement, self.config))
        return measurement

    def run(self, prefetch: int = 4) -> list[FrameMeasurement]:
        """Measure every frame; returns the measurements in frame order.

        A static lock found late lowers the confidence of all its frames (see
        :meth:`TrackQuality.apply_lock`); :meth:`report` then tells the whole run.
        """
        try:
            measurements = [self.process(frame) for frame in self.frames(prefetch)]
        finally:
            self.close()
        self.finish(len(measurements))
        return self.quality.apply_lock(measurements)

    def finish(self, frames_decoded: int, reached_end: bool = True) -> None:
        """The end of the run: the static guard's last look, and the truncation check when
        the video was read to its end (``reached_end``); a run stopped early (Ctrl-C) did
        not decode every frame, and that says nothing about the file."""
        self.truncation = find_truncation(self.info, frames_decoded) if reached_end else None
        self.quality.finish()

    def report(self) -> QualityReport:
        """The quality report of the frames processed so far."""
        fit = self.pivot_fit
        return self.quality.report(self.detector_name, self.detector_reason,
                                   fit.residual_rms_px if fit is not None else math.nan,
                                   self.truncation)

    def close(self) -> None:
        """Finish the annotated video."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None


def write_measurements_csv(path: str | Path, measurements: list[FrameMeasurement]) -> None:
    """Write measurements, one row per frame, columns :data:`MEASUREMENT_COLUMNS` (NaN as 'nan')."""
    with Path(path).open('w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(MEASUREMENT_COLUMNS)
        for m in measurements:
            writer.writerow([m.frame_index] + [repr(float(getattr(m, c)))
                                               for c in MEASUREMENT_COLUMNS[1:8]]
                            + [int(m.occluded), repr(float(m.predicted_angle_rad))])


def camera_path_for(csv_path: str | Path) -> Path:
    """The camera's motion written beside a tracked CSV: ``<stem>_camera.csv``."""
    path = Path(csv_path)
    return path.with_name(path.stem + '_camera.csv')


def write_motion_csv(path: str | Path, records: list[MotionRecord]) -> None:
    """Write the camera's motion, one row per frame, columns :data:`MOTION_COLUMNS`."""
    with Path(path).open('w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(MOTION_COLUMNS)
        for r in records:
            writer.writerow([r.frame_index, repr(r.shift_u_px), repr(r.shift_v_px),
                             repr(r.roll_rad), repr(r.magnitude_px), int(r.estimated)])


def quality_path_for(csv_path: str | Path) -> Path:
    """The quality report written beside a tracked CSV: ``<stem>_quality.json``."""
    path = Path(csv_path)
    return path.with_name(path.stem + '_quality.json')


def write_quality_json(path: str | Path, report: QualityReport, video: str | Path) -> None:
    """Write a run's quality report as JSON (NaN as null)."""
    data = {'video': str(video), **report.as_dict()}
    Path(path).write_text(json.dumps(data, indent=2, allow_nan=False) + '\n')


def read_measurements_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a ``slung-track`` CSV into float arrays by column."""
    file_path = Path(path)
    if not file_path.is_file():
        raise SlungVisionError(f'tracked-angle file {str(file_path)!r} does not exist')
    with file_path.open(newline='') as stream:
        reader = csv.DictReader(stream)
        fields = reader.fieldnames or []
        missing = [c for c in REQUIRED_MEASUREMENT_COLUMNS if c not in fields]
        if missing:
            raise SlungVisionError(f'tracked-angle file {str(file_path)!r} lacks columns {missing}')
        rows = list(reader)
    # A CSV from before issue 24 has no occlusion columns: none occluded, nothing predicted.
    defaults = {'occluded': '0', 'predicted_angle_rad': 'nan'}
    return {c: np.array([float(row.get(c, defaults.get(c, 'nan'))) for row in rows])
            for c in MEASUREMENT_COLUMNS}


@dataclass(frozen=True)
class SwingState:
    """The swing of one frame with its rate (NaN where not measured).

    Attributes
    ----------
    frame_index : int
        The frame [-].
    time_s : float
        Its time [s].
    swing_angle_rad, swing_rate_rad_s : float
        theta [rad] and its finite-difference rate [rad/s].
    """

    frame_index: int
    time_s: float
    swing_angle_rad: float
    swing_rate_rad_s: float


class SwingRates:
    """Per-frame swing angles with rates by finite differences, for ``LoadState``.

    The rate of frame k is the central difference over frames k-1 and k+1 when both
    are tracked, the one-sided difference when only one neighbour is, and NaN when
    neither is (a lost frame never lends its neighbour a rate). So a frame's state is
    ready when the next frame arrives: :meth:`push` returns the previous frame's state,
    :meth:`flush` the last one. (The centre's position and velocity follow from the
    angle, the rate and the sling: ``slung_sim.ros_common.conversions.load_state_message``.)
    """

    def __init__(self) -> None:
        self._window: list[tuple[int, float, float]] = []   # (index, t, theta), at most 3

    def push(self, frame_index: int, time_s: float, swing_angle_rad: float) -> SwingState | None:
        """Add a frame (NaN angle when lost); return the state of the frame before, if any."""
        self._window = [*self._window, (frame_index, time_s, swing_angle_rad)][-3:]
        if len(self._window) < 2:
            return None
        before = self._window[-3] if len(self._window) == 3 else None
        return self._state(before, self._window[-2], self._window[-1])

    def flush(self) -> SwingState | None:
        """The state of the last frame pushed (its rate from the frame before)."""
        if not self._window:
            return None
        before = self._window[-2] if len(self._window) >= 2 else None
        state = self._state(before, self._window[-1], None)
        self._window = []
        return state

    @staticmethod
    def _state(before: tuple[int, float, float] | None, current: tuple[int, float, float],
               after: tuple[int, float, float] | None) -> SwingState:
        index, time_s, angle = current
        before_ok = before is not None and math.isfinite(before[2])
        after_ok = after is not None and math.isfinite(after[2])
        rate = math.nan
        if math.isfinite(angle) and (before_ok or after_ok):
            first = before if before is not None and before_ok else current
            last = after if after is not None and after_ok else current
            dt = last[1] - first[1]
            rate = (last[2] - first[2]) / dt if dt > 0.0 else math.nan
        return SwingState(index, time_s, angle, rate)
