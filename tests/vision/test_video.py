"""Video input: clear errors for bad files, the video's own frame times, prefetching."""
from __future__ import annotations

import math
import threading

import cv2
import numpy as np
import pytest

from slung_vision.errors import SlungVisionError
from slung_vision.video import FrameTimer, iter_frames, open_video, open_writer, probe_video


def write_video(path, frame_count: int, fps: float = 30.0, size=(64, 48)) -> None:
    writer = open_writer(path, fps, *size)
    for index in range(frame_count):
        frame = np.full((size[1], size[0], 3), 40 + 2 * index % 200, np.uint8)
        writer.write(frame)
    writer.release()


@pytest.fixture(params=['.mkv', '.avi', '.mp4'])
def good_video(request, tmp_path):
    path = tmp_path / f'good{request.param}'
    write_video(path, 12, fps=24.0)
    return path


def test_missing_video_names_the_file(tmp_path) -> None:
    with pytest.raises(SlungVisionError, match=r"'.*none\.mkv' does not exist"):
        open_video(tmp_path / 'none.mkv')


def test_a_directory_is_not_a_video(tmp_path) -> None:
    folder = tmp_path / 'folder.avi'
    folder.mkdir()
    with pytest.raises(SlungVisionError, match='is not a file'):
        open_video(folder)


def test_junk_is_refused_by_decoding_whatever_its_suffix(tmp_path) -> None:
    path = tmp_path / 'clip.MOV'
    path.write_bytes(b'x' * 100)
    with pytest.raises(SlungVisionError, match=r"clip\.MOV.*not a video FFmpeg decodes"):
        open_video(path)


def write_with_codec(path, fourcc: str, frame_count: int = 12, size=(64, 48)) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 24.0, size)
    assert writer.isOpened(), f'this OpenCV cannot write {fourcc} to {path.suffix}'
    for index in range(frame_count):
        writer.write(np.full((size[1], size[0], 3), 40 + 10 * index, np.uint8))
    writer.release()


@pytest.mark.parametrize(('name', 'fourcc'), [('phone.MOV', 'mp4v'), ('clip.mov', 'mp4v'),
                                              ('clip.webm', 'VP80'), ('clip.mkv', 'FFV1')])
def test_any_container_ffmpeg_decodes_is_read(tmp_path, name, fourcc) -> None:
    path = tmp_path / name
    write_with_codec(path, fourcc)
    info = probe_video(path)
    assert (info.width_px, info.height_px) == (64, 48)
    assert len(list(iter_frames(path))) == 12


def test_a_video_is_judged_by_its_bytes_not_its_suffix(tmp_path, good_video) -> None:
    renamed = tmp_path / 'recording.bin'
    renamed.write_bytes(good_video.read_bytes())
    assert len(list(iter_frames(renamed))) == 12


def test_empty_file_is_refused(tmp_path) -> None:
    path = tmp_path / 'empty.mp4'
    path.touch()
    with pytest.raises(SlungVisionError, match=r'empty \(0 bytes\)'):
        open_video(path)


@pytest.mark.parametrize('suffix', ['.mkv', '.avi', '.mp4'])
def test_junk_bytes_are_not_a_video(tmp_path, suffix) -> None:
    path = tmp_path / f'junk{suffix}'
    path.write_bytes(bytes(range(256)) * 40)
    pattern = f'junk\\{suffix}.*(not a video FFmpeg decodes|no decodable frame)'
    with pytest.raises(SlungVisionError, match=pattern):
        open_video(path)


def test_truncated_video_is_corrupt(good_video, tmp_path) -> None:
    cut = tmp_path / f'cut{good_video.suffix}'
    cut.write_bytes(good_video.read_bytes()[:150])
    with pytest.raises(SlungVisionError, match='cut'):
        open_video(cut)


def test_video_without_frames_is_refused(tmp_path) -> None:
    path = tmp_path / 'noframes.avi'
    write_video(path, 0)
    if path.exists() and path.stat().st_size > 0:
        with pytest.raises(SlungVisionError, match=r'no decodable frame|not a video'):
            open_video(path)
    else:
        with pytest.raises(SlungVisionError, match=r'empty|does not exist'):
            open_video(path)


def test_probe_reports_the_declared_stream(good_video) -> None:
    info = probe_video(good_video)
    assert (info.width_px, info.height_px) == (64, 48)
    assert info.fps == pytest.approx(24.0)
    assert info.frame_count in (12, -1)


def test_frame_times_are_the_videos_own_plus_the_start(good_video) -> None:
    frames = list(iter_frames(good_video, start_time_s=100.0))
    assert [f.index for f in frames] == list(range(12))
    times = np.array([f.time_s for f in frames])
    # Matroska stores times in milliseconds; AVI and MP4 in frame units.
    assert np.allclose(times, 100.0 + np.arange(12) / 24.0, atol=1e-3 + 1e-12)
    assert np.all(np.diff(times) > 0.0)
    assert frames[0].image.shape == (48, 64, 3) and frames[0].image.dtype == np.uint8


def test_frame_timer_falls_back_to_index_over_fps() -> None:
    timer = FrameTimer(fps=10.0, start_time_s=5.0)
    # A container that reports no time (0 for every frame, or NaN): index / fps.
    assert [timer.time_s(k, 0.0) for k in range(4)] == pytest.approx([5.0, 5.1, 5.2, 5.3])
    nan_timer = FrameTimer(fps=4.0)
    assert [nan_timer.time_s(k, math.nan) for k in range(3)] == pytest.approx([0.0, 0.25, 0.5])
    # Own times are used while they increase.
    own = FrameTimer(fps=10.0)
    assert [own.time_s(k, ms) for k, ms in enumerate([0.0, 120.0, 250.0, 250.0, 400.0])] == \
        pytest.approx([0.0, 0.12, 0.25, 0.35, 0.4])


@pytest.mark.parametrize('fps', [0.0, -1.0, math.nan, math.inf])
def test_frame_timer_needs_a_frame_rate(fps) -> None:
    with pytest.raises(SlungVisionError, match='fps'):
        FrameTimer(fps)


def test_prefetched_frames_equal_the_plain_ones(good_video) -> None:
    plain = list(iter_frames(good_video))
    fetched = list(iter_frames(good_video, prefetch=3))
    assert [f.index for f in fetched] == [f.index for f in plain]
    assert [f.time_s for f in fetched] == [f.time_s for f in plain]
    assert all(np.array_equal(a.image, b.image) for a, b in zip(plain, fetched))


def test_leaving_a_prefetched_loop_early_stops_the_reader(good_video) -> None:
    before = threading.active_count()
    frames = iter_frames(good_video, prefetch=1)
    first = next(frames)
    assert first.index == 0
    frames.close()
    assert threading.active_count() == before


def test_lossless_mkv_roundtrip(tmp_path) -> None:
    path = tmp_path / 'lossless.mkv'
    rng = np.random.default_rng(1)
    images = [rng.integers(0, 256, (48, 64, 3), dtype=np.uint8) for _ in range(3)]
    writer = open_writer(path, 30.0, 64, 48)
    for image in images:
        writer.write(image)
    writer.release()
    assert all(np.array_equal(a, f.image) for a, f in zip(images, iter_frames(path)))


@pytest.mark.parametrize('name, fps, size, message', [
    ('out.webm', 30.0, (64, 48), r"suffix '\.webm'"),
    ('out.mkv', 0.0, (64, 48), 'fps'),
    ('out.mkv', 30.0, (0, 48), 'frame size'),
    ('missing/out.mkv', 30.0, (64, 48), 'does not exist'),
])
def test_writer_errors(tmp_path, name, fps, size, message) -> None:
    with pytest.raises(SlungVisionError, match=message):
        open_writer(tmp_path / name, fps, *size)
