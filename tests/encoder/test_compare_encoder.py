"""The paper's Fig. 2 workflow end to end: encoder log + video -> tracked angles ->
overlay, RMS error and the clock offset, through the command-line tools.

A Case 4 video (slung-render) and the encoder log of the same motion
(slung-encoder-log, its clock offset and drifting) are compared by slung-compare after
slung-track. The offset must be found within one frame period; the RMS error must be
within what the parts account for (triangle inequality, each part bounded):

- the tracker's own error, measured here against the renderer's truth;
- the encoder's rounding, at most q/2;
- timing: |theta'| RMS times (the offset's error + the drift's spread over the record,
  d T / sqrt(12)), the clock error a single offset cannot remove;
- linear interpolation of the 1 kHz encoder at the frame times, max|theta''| dt^2 / 8.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from slung_sim.bag.compare import trace_from_csv
from slung_sim.tools import compare_cli, encoder_log_cli

vision = pytest.importorskip('slung_vision.tools.render_cli')
from slung_vision.render.planar import read_truth_csv  # noqa: E402 (after the importorskip)
from slung_vision.tools import track_cli  # noqa: E402

FPS = 30.0
COUNTS_PER_REVOLUTION = 16384.0
CLOCK_OFFSET_S = 2.3456
DRIFT_PPM = 40.0
DURATION_S = 12.0


@pytest.mark.slow
def test_encoder_log_against_tracked_video(tmp_path, capsys):
    video = tmp_path / 'case4.mkv'
    log = tmp_path / 'case4_encoder.csv'
    tracked = tmp_path / 'case4_tracked.csv'
    figure = tmp_path / 'encoder_vs_video.png'
    assert vision.main([str(video), '--case', '4', '--duration-s', str(DURATION_S),
                        '--width', '320', '--height', '240', '--fps', str(FPS)]) == 0
    assert encoder_log_cli.main([
        str(log), '--case', '4', '--duration-s', str(DURATION_S),
        '--counts-per-revolution', str(COUNTS_PER_REVOLUTION),
        '--clock-offset-s', str(CLOCK_OFFSET_S), '--drift-ppm', str(DRIFT_PPM)]) == 0
    assert track_cli.main([str(video), '-o', str(tracked), '--calibrate-pivot',
                           '--quiet']) == 0
    capsys.readouterr()
    assert compare_cli.main([str(log), str(tracked), '--counts-per-revolution',
                             str(COUNTS_PER_REVOLUTION), '-o', str(figure), '--json']) == 0
    report = json.loads(capsys.readouterr().out)
    assert figure.stat().st_size > 0

    # The offset: the encoder's clock reads CLOCK_OFFSET_S + d t at motion time t; the
    # single offset that fits best is its value in the middle of the common record.
    truth = read_truth_csv(str(video).replace('.mkv', '_truth.csv'))
    middle_s = 0.5 * (truth['time_s'][0] + truth['time_s'][-1])
    expected_offset = -(CLOCK_OFFSET_S + DRIFT_PPM * 1e-6 * middle_s)
    offset_error = report['clock_offset_s'] - expected_offset
    assert abs(offset_error) <= 1.0 / FPS

    # What the RMS error may be (module docstring).
    track = trace_from_csv(tracked)
    lost = ~np.isfinite(track.value)
    tracker_error = track.value[~lost] - truth['swing_angle_rad'][~lost]
    tracker_rms = float(np.sqrt(np.mean(tracker_error ** 2)))
    q = 2.0 * math.pi / COUNTS_PER_REVOLUTION
    t = truth['time_s']
    rate = np.gradient(truth['swing_angle_rad'], t)
    acceleration = np.gradient(rate, t)
    rate_rms = float(np.sqrt(np.mean(rate ** 2)))
    record_s = t[-1] - t[0]
    timing = rate_rms * (abs(offset_error) + DRIFT_PPM * 1e-6 * record_s / math.sqrt(12.0))
    interpolation = float(np.max(np.abs(acceleration))) * 1e-3 ** 2 / 8.0
    bound = tracker_rms + q / 2.0 + timing + interpolation
    assert report['rms_error'] <= bound
    print(f"offset {report['clock_offset_s']:.5f} s (expected {expected_offset:.5f}, "
          f"error {offset_error * 1e3:.3f} ms); RMS {math.degrees(report['rms_error']):.4f} "
          f"deg within {math.degrees(bound):.4f} deg (tracker alone "
          f"{math.degrees(tracker_rms):.4f} deg)")


def test_compare_reads_an_encoder_log_in_counts(tmp_path, capsys):
    """The log's counts need counts_per_revolution: one clear line without it."""
    log = tmp_path / 'log.csv'
    assert encoder_log_cli.main([str(log), '--case', '1', '--duration-s', '2']) == 0
    other = tmp_path / 'shifted.csv'
    assert encoder_log_cli.main([str(other), '--case', '1', '--duration-s', '2',
                                 '--clock-offset-s', '0.125']) == 0
    capsys.readouterr()
    assert compare_cli.main([str(log), str(other), '-o', str(tmp_path / 'x.png')]) == 2
    assert 'counts_per_revolution' in capsys.readouterr().err
    assert compare_cli.main([str(log), str(other), '--counts-per-revolution', '4096',
                             '-o', str(tmp_path / 'x.png'), '--json']) == 0
    report = json.loads(capsys.readouterr().out)
    # Same motion, b's clock 0.125 s ahead; found to a fraction of the 1 ms sample.
    assert report['clock_offset_s'] == pytest.approx(0.125, abs=1e-4)
