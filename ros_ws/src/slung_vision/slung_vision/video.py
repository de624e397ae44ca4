"""Reading and writing tunnel video with checks at the boundary.

Pure OpenCV; no rclpy. A video that is missing, not a video, corrupt or empty raises
:class:`~slung_vision.errors.SlungVisionError` naming the file, before any frame is
analysed, so that a run never starts on a file it cannot read. Any container that
OpenCV's FFmpeg decodes is read (.avi, .mp4, .mkv, .mov, .webm, a phone's .MOV):
a file is judged by decoding its first frame, never by its suffix.
"""
from __future__ import annotations

import contextlib
import math
import queue
import threading
from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import cv2
import numpy as np

from slung_vision.errors import SlungVisionError

#: Codec written for each container. FFV1 (in .mkv) is lossless; MJPG (in .avi) is
#: written by OpenCV's own MJPEG encoder, whose quality can be set; mp4v is what the
#: OpenCV wheel can put in .mp4 (it has no avc1 encoder).
CODEC_FOR_SUFFIX: dict[str, str] = {'.mkv': 'FFV1', '.avi': 'MJPG', '.mp4': 'mp4v',
                                     '.mov': 'mp4v'}


@dataclass(frozen=True)
class VideoInfo:
    """What a video file declares about itself.

    Attributes
    ----------
    path : Path
        The file.
    width_px, height_px : int
        Frame size [px].
    fps : float
        Declared frame rate [1/s]; NaN when the container declares none.
    frame_count : int
        Declared number of frames [-]; -1 when the container does not say.
    fourcc : str
        The codec's four-character code.
    """

    path: Path
    width_px: int
    height_px: int
    fps: float
    frame_count: int
    fourcc: str


@dataclass(frozen=True)
class Frame:
    """One decoded frame.

    Attributes
    ----------
    index : int
        Index of the frame in the video, from 0 [-].
    time_s : float
        Frame time: the video's own presentation time when it has one, else index / fps,
        plus the start time [s].
    image : numpy.ndarray
        BGR image, shape (height, width, 3), uint8.
    """

    index: int
    time_s: float
    image: np.ndarray


def _fourcc_text(code: float) -> str:
    value = int(code)
    return ''.join(chr((value >> (8 * k)) & 0xFF) for k in range(4)).strip('\x00')


def check_video_path(path: str | Path) -> Path:
    """Check that ``path`` names an existing, non-empty file (whatever its suffix: whether
    it is a video is decided by decoding it, in :func:`open_video`).

    Parameters
    ----------
    path : str or Path
        The video file.

    Returns
    -------
    Path
        The path.

    Raises
    ------
    SlungVisionError
        If the file is missing, a directory or empty.
    """
    video_path = Path(path)
    if not video_path.exists():
        raise SlungVisionError(f'video file {str(video_path)!r} does not exist')
    if not video_path.is_file():
        raise SlungVisionError(f'video path {str(video_path)!r} is not a file')
    if video_path.stat().st_size == 0:
        raise SlungVisionError(f'video file {str(video_path)!r} is empty (0 bytes)')
    return video_path


def open_video(path: str | Path) -> tuple[cv2.VideoCapture, VideoInfo]:
    """Open a video file for reading and check that it holds at least one frame.

    Parameters
    ----------
    path : str or Path
        A video file of any container FFmpeg decodes (the suffix does not matter).

    Returns
    -------
    capture : cv2.VideoCapture
        Positioned at the first frame.
    info : VideoInfo
        What the file declares.

    Raises
    ------
    SlungVisionError
        Missing, empty, not a video or corrupt, or no decodable frame.
    """
    video_path = check_video_path(path)
    capture = cv2.VideoCapture(str(video_path))
    if not capture.isOpened():
        raise SlungVisionError(
            f'video file {str(video_path)!r} cannot be opened: not a video FFmpeg decodes, '
            'or corrupt')
    ok, first = capture.read()
    if not ok or first is None or first.size == 0:
        capture.release()
        raise SlungVisionError(
            f'video file {str(video_path)!r} has no decodable frame (zero frames or corrupt)')
    fps = float(capture.get(cv2.CAP_PROP_FPS))
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    info = VideoInfo(
        path=video_path,
        width_px=int(first.shape[1]),
        height_px=int(first.shape[0]),
        fps=fps if math.isfinite(fps) and fps > 0.0 else math.nan,
        frame_count=count if count > 0 else -1,
        fourcc=_fourcc_text(capture.get(cv2.CAP_PROP_FOURCC)),
    )
    # Reopen rather than seek: seeking back to 0 is not exact for every codec.
    capture.release()
    capture = cv2.VideoCapture(str(video_path))
    return capture, info


def probe_video(path: str | Path) -> VideoInfo:
    """Check a video file and return what it declares (see :func:`open_video`)."""
    capture, info = open_video(path)
    capture.release()
    return info


class FrameTimer:
    """Frame times from the video's own presentation times, falling back to index / fps.

    A container that gives no time (or a time that does not increase) gets
    ``previous + 1 / fps`` for that frame, so the times stay strictly increasing.

    Parameters
    ----------
    fps : float
        Frame rate used for the fallback [1/s]; must be finite and > 0.
    start_time_s : float
        Added to every frame time [s].
    """

    def __init__(self, fps: float, start_time_s: float = 0.0) -> None:
        if not (math.isfinite(fps) and fps > 0.0):
            raise SlungVisionError(f'frame rate fps={fps!r} must be finite and > 0')
        if not math.isfinite(start_time_s):
            raise SlungVisionError(f'start_time_s={start_time_s!r} must be finite')
        self.fps = float(fps)
        self.start_time_s = float(start_time_s)
        self._previous_s: float | None = None

    def time_s(self, index: int, position_ms: float) -> float:
        """Return the time of frame ``index`` whose decoder position is ``position_ms``."""
        own_s = position_ms / 1000.0
        if self._previous_s is None:
            media_s = own_s if math.isfinite(own_s) and own_s >= 0.0 else index / self.fps
        elif math.isfinite(own_s) and own_s > self._previous_s:
            media_s = own_s
        else:
            media_s = self._previous_s + 1.0 / self.fps
        self._previous_s = media_s
        return media_s + self.start_time_s


def iter_frames(path: str | Path, start_time_s: float = 0.0,
                fps_fallback: float = math.nan, prefetch: int = 0) -> Generator[Frame, None, None]:
    """Decode a video frame by frame.

    Parameters
    ----------
    path : str or Path
        The video file (checked as in :func:`open_video`).
    start_time_s : float
        Added to every frame time [s].
    fps_fallback : float
        Frame rate used when the file declares none [1/s]; NaN to require one.
    prefetch : int
        When > 0, decode in a background thread into a queue of this many frames, so
        decoding overlaps the analysis (OpenCV releases the GIL while decoding).

    Yields
    ------
    Frame
        Index, time and image of each frame, in order.

    Raises
    ------
    SlungVisionError
        For a bad file, or a video with no frame rate and no ``fps_fallback``.
    """
    capture, info = open_video(path)
    fps = info.fps if math.isfinite(info.fps) else fps_fallback
    if not (math.isfinite(fps) and fps > 0.0):
        capture.release()
        raise SlungVisionError(
            f'video file {str(info.path)!r} declares no frame rate; give fps_fallback > 0')
    timer = FrameTimer(fps, start_time_s)
    if prefetch > 0:
        yield from _iter_prefetched(capture, timer, prefetch)
        return
    try:
        index = 0
        while True:
            ok, image = capture.read()
            if not ok:
                break
            yield Frame(index, timer.time_s(index, capture.get(cv2.CAP_PROP_POS_MSEC)), image)
            index += 1
    finally:
        capture.release()


def _iter_prefetched(capture: cv2.VideoCapture, timer: FrameTimer,
                     depth: int) -> Iterator[Frame]:
    frames: queue.Queue[Frame | None] = queue.Queue(maxsize=depth)   # None: the end
    stop = threading.Event()

    def decode() -> None:
        index = 0
        try:
            while not stop.is_set():
                ok, image = capture.read()
                if not ok:
                    break
                frames.put(Frame(index, timer.time_s(index, capture.get(cv2.CAP_PROP_POS_MSEC)),
                                 image))
                index += 1
        finally:
            frames.put(None)

    reader = threading.Thread(target=decode, name='video-decode', daemon=True)
    reader.start()
    try:
        while True:
            item = frames.get()
            if item is None:
                break
            yield item
    finally:
        stop.set()
        # Drain so that a reader blocked on a full queue sees the stop flag.
        while reader.is_alive():
            with contextlib.suppress(queue.Empty):
                frames.get(timeout=0.05)
        reader.join()
        capture.release()


def open_writer(path: str | Path, fps: float, width_px: int, height_px: int,
                quality: int = 95) -> cv2.VideoWriter:
    """Open a colour video writer with the codec for the file's suffix.

    Parameters
    ----------
    path : str or Path
        .mkv (FFV1, lossless), .avi (MJPG at ``quality``), .mp4 or .mov (mp4v).
    fps : float
        Frame rate [1/s], > 0.
    width_px, height_px : int
        Frame size [px], > 0.
    quality : int
        MJPG quality, 1..100 (ignored for the other codecs).

    Returns
    -------
    cv2.VideoWriter
        An opened writer; the caller releases it.

    Raises
    ------
    SlungVisionError
        Unsupported suffix, bad size or rate, or a writer that will not open.
    """
    out_path = Path(path)
    suffix = out_path.suffix.lower()
    if suffix not in CODEC_FOR_SUFFIX:
        raise SlungVisionError(
            f'output video {str(out_path)!r} has suffix {out_path.suffix!r}; '
            f'expected one of {", ".join(CODEC_FOR_SUFFIX)}')
    if not (math.isfinite(fps) and fps > 0.0):
        raise SlungVisionError(f'output frame rate fps={fps!r} must be finite and > 0')
    if width_px <= 0 or height_px <= 0:
        raise SlungVisionError(f'output frame size {width_px}x{height_px} must be positive')
    if not 1 <= quality <= 100:
        raise SlungVisionError(f'MJPG quality={quality} must be in 1..100')
    if not out_path.parent.is_dir():
        raise SlungVisionError(f'output folder {str(out_path.parent)!r} does not exist')
    fourcc = cv2.VideoWriter.fourcc(*CODEC_FOR_SUFFIX[suffix])
    if suffix == '.avi':
        # OpenCV's own MJPEG writer honours VIDEOWRITER_PROP_QUALITY; FFmpeg's does not.
        writer = cv2.VideoWriter(str(out_path), cv2.CAP_OPENCV_MJPEG, fourcc, float(fps),
                                 (int(width_px), int(height_px)))
        if writer.isOpened():
            writer.set(cv2.VIDEOWRITER_PROP_QUALITY, float(quality))
    else:
        writer = cv2.VideoWriter(str(out_path), fourcc, float(fps),
                                 (int(width_px), int(height_px)))
    if not writer.isOpened():
        raise SlungVisionError(
            f'cannot open output video {str(out_path)!r} with codec {CODEC_FOR_SUFFIX[suffix]}')
    return writer


def percentile_stack(stack: np.ndarray, percentile: float) -> np.ndarray:
    """Per-pixel percentile (nearest rank) along the first axis, as uint8-exact partition."""
    rank = round(percentile / 100.0 * (stack.shape[0] - 1))
    return cast(np.ndarray, np.partition(stack, rank, axis=0)[rank])


def learn_background(path: str | Path, sample_count: int = 60,
                     align: Callable[[Frame], np.ndarray] | None = None,
                     percentile: float = 50.0) -> np.ndarray:
    """The empty view, learned as a per-pixel percentile of frames spread over a video.

    With the median (50), a pixel gets the background's grey level as long as the load
    covers it in fewer than half of the sampled frames; a swing less than about twice
    the load's width leaves a "ghost" of the load where it dwells near the extremes.
    A load darker than its background only darkens a pixel, so the 75th percentile is
    the background wherever the load covers it in fewer than three quarters of the
    frames (the 25th for a brighter load), at the cost of a bias of about 0.7 noise
    standard deviations (:attr:`BackgroundDetection.empty_view_percentile`).

    Parameters
    ----------
    path : str or Path
        The video.
    sample_count : int
        Frames sampled evenly over the video, >= 3.
    align : callable, optional
        ``align(frame) -> image`` of every decoded frame, in order (e.g. warped into
        the first frame's coordinates for a moving camera); the chosen ones are
        sampled from what it returns.
    percentile : float
        The per-pixel percentile of the samples taken as the empty view [0..100].

    Returns
    -------
    numpy.ndarray
        Grey (height, width) uint8 image.
    """
    if int(sample_count) != sample_count or sample_count < 3:
        raise SlungVisionError(f'background_frames={sample_count!r} must be an integer >= 3')
    if not 0.0 <= percentile <= 100.0:
        raise SlungVisionError(f'background percentile {percentile!r} must be in 0..100')
    info = probe_video(path)
    total = info.frame_count if info.frame_count > 0 else None
    if total is None:
        total = sum(1 for _ in iter_frames(path, fps_fallback=1.0))
    wanted = set(np.linspace(0, total - 1, min(int(sample_count), total))
                 .round().astype(int).tolist())
    samples = []
    for frame in iter_frames(path, fps_fallback=1.0):
        image = align(frame) if align is not None else frame.image
        if frame.index in wanted:
            samples.append(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
    return percentile_stack(np.stack(samples), percentile)


def sample_frames(path: str | Path, count: int) -> list[Frame]:
    """Up to ``count`` frames spread evenly over the decodable part of a video.

    A survey must cost little next to the tracking pass itself, so:

    - MJPG: the packets are demuxed without decoding (OpenCV's raw mode), counted,
      and only the chosen ones are decoded as JPEG images (``cv2.imdecode``, within a
      few grey levels of FFmpeg's decoder);
    - long videos of other codecs: by seeking (OpenCV decodes about 16 frames per seek);
    - short ones: one sequential pass that converts only the chosen frames.

    A video that ends before its declared frame count gives frames spread over what
    it has.

    Parameters
    ----------
    path : str or Path
        The video (checked as in :func:`open_video`).
    count : int
        Frames wanted, >= 1.

    Returns
    -------
    list of Frame
        In index order, distinct indices; ``time_s`` is index / fps (NaN without fps).
    """
    capture, info = open_video(path)
    capture.release()

    def frame(index: int, image: np.ndarray) -> Frame:
        return Frame(index, index / info.fps if math.isfinite(info.fps) else math.nan, image)

    def spread(total: int) -> list[int]:
        return sorted(set(np.linspace(0, total - 1, max(1, min(count, total))).round()
                          .astype(int).tolist()))

    if info.fourcc.upper() in ('MJPG', 'MJPEG'):
        frames = _sample_mjpeg(str(info.path), spread)
        if frames:
            return [frame(k, image) for k, image in frames]
    if info.frame_count > 20 * count:
        frames = _sample_by_seeking(str(info.path), spread(info.frame_count))
        if frames:
            return [frame(k, image) for k, image in frames]
    # Sequential: one pass to count (grab, no colour conversion), one to convert.
    frames = _sample_in_two_passes(lambda: cv2.VideoCapture(str(info.path)), spread,
                                   lambda image: image)
    return [frame(k, image) for k, image in frames or []]


def _sample_in_two_passes(open_capture: Callable[[], cv2.VideoCapture | None],
                          spread: Callable[[int], list[int]],
                          convert: Callable[[np.ndarray], np.ndarray | None]
                          ) -> list[tuple[int, np.ndarray]] | None:
    """Count the frames with ``grab``, then retrieve the ``spread`` of them, converted.

    Returns None when a capture cannot be opened or a retrieved frame cannot be
    converted (the caller then reads another way).
    """
    capture = open_capture()
    if capture is None:
        return None
    total = 0
    while capture.grab():
        total += 1
    capture.release()
    if total == 0:
        return None
    wanted = set(spread(total))
    capture = open_capture()
    if capture is None:
        return None
    out = []
    try:
        for index in range(total):
            if not capture.grab():
                break
            if index in wanted:
                ok, retrieved = capture.retrieve()
                image = convert(retrieved) if ok and retrieved is not None else None
                if image is None:
                    return None
                out.append((index, image))
    finally:
        capture.release()
    return out


def _sample_mjpeg(path: str, spread: Callable[[int], list[int]]
                  ) -> list[tuple[int, np.ndarray]] | None:
    """MJPG packets counted undecoded (OpenCV's raw mode), the chosen ones decoded as
    JPEG images; None when the packets are not JPEG images after all."""
    def raw_capture() -> cv2.VideoCapture | None:
        capture = cv2.VideoCapture(path, cv2.CAP_FFMPEG)
        if not capture.isOpened() or not capture.set(cv2.CAP_PROP_FORMAT, -1):
            capture.release()
            return None
        return capture

    return _sample_in_two_passes(raw_capture, spread,
                                 lambda packet: cv2.imdecode(packet.reshape(-1), cv2.IMREAD_COLOR))


def _sample_by_seeking(path: str, wanted: list[int]) -> list[tuple[int, np.ndarray]]:
    """The wanted frames by seeking; stops at the first that cannot be read (truncated)."""
    capture = cv2.VideoCapture(path)
    out = []
    try:
        for index in wanted:
            if not capture.set(cv2.CAP_PROP_POS_FRAMES, float(index)):
                break
            ok, image = capture.read()
            if not ok or image is None:
                break
            out.append((index, image))
    finally:
        capture.release()
    return out


@dataclass(frozen=True)
class Truncation:
    """A video that ends before what it declares.

    Attributes
    ----------
    decoded_frames : int
        Frames that could be decoded [-].
    declared_frames : int
        Frames the container declares [-] (-1 when it does not say).
    decoded_s : float
        Time of the last decoded frame plus one frame interval [s].
    declared_s : float
        Declared length, declared frames / fps [s] (NaN when unknown).
    """

    decoded_frames: int
    declared_frames: int
    decoded_s: float
    declared_s: float

    def describe(self) -> str:
        """One line with both numbers."""
        return (f'truncated video: {self.decoded_frames} frames decoded of '
                f'{self.declared_frames} declared ({self.decoded_s:.2f} s of '
                f'{self.declared_s:.2f} s)')


def find_truncation(info: VideoInfo, decoded_frames: int) -> Truncation | None:
    """A :class:`Truncation` when fewer frames were decoded than the video declares.

    One frame of slack is allowed (containers round their declared count).
    """
    if info.frame_count <= 0 or decoded_frames >= info.frame_count - 1:
        return None
    period = 1.0 / info.fps if math.isfinite(info.fps) else math.nan
    return Truncation(decoded_frames, info.frame_count, decoded_frames * period,
                      info.frame_count * period)
