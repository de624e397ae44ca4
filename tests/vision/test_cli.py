"""slung-render, slung-track and the parameter files, end to end on small videos."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from slung_vision import params
from slung_vision.errors import SlungVisionError
from slung_vision.render.planar import read_truth_csv
from slung_vision.session import read_measurements_csv
from slung_vision.tools import render_cli, track_cli
from slung_vision.video import probe_video

CONFIG_DIR = Path(__file__).resolve().parents[2] / 'ros_ws' / 'src' / 'slung_vision' / 'config'


def write_trace(path: Path, amplitude_rad: float = 0.3, duration_s: float = 4.0) -> None:
    t = np.arange(0.0, duration_s + 1e-9, 1e-3)
    theta = amplitude_rad * np.cos(4.5 * t)
    np.savetxt(path, np.column_stack([t, theta]), delimiter=',', header='time_s,swing_angle_rad',
               comments='')


def render(tmp_path: Path, name: str, *extra: str) -> tuple[Path, dict]:
    trace = tmp_path / 'trace.csv'
    write_trace(trace)
    video = tmp_path / name
    assert render_cli.main([str(video), '--trace', str(trace), '--width', '320', '--height', '240',
                            *extra]) == 0
    return video, read_truth_csv(video.with_name(video.stem + '_truth.csv'))


def pivot_options(capsys) -> list[str]:
    # slung-render prints the pivot it used.
    text = capsys.readouterr().out
    start = text.index('pivot (') + len('pivot (')
    u, v = text[start:text.index(')', start)].split(', ')
    return ['--pivot-u-px', u, '--pivot-v-px', v.split(' ')[0]]


def test_render_then_track_to_csv(tmp_path, capsys) -> None:
    video, truth = render(tmp_path, 'run.avi', '--noise-std', '3', '--motion-blur', '0.4',
                          '--clutter', '10', '--quality', '95')
    options = pivot_options(capsys)
    out = tmp_path / 'tracked.csv'
    assert track_cli.main([str(video), '-o', str(out), *options]) == 0
    table = read_measurements_csv(out)
    assert np.array_equal(table['frame_index'], truth['frame_index'])
    error = np.degrees(table['swing_angle_rad'] - truth['swing_angle_rad'])
    assert np.sqrt(np.mean(error ** 2)) < 1.0
    assert np.all(np.isnan(table['trailing_angle_rad']))
    summary = capsys.readouterr().out
    assert f'{truth["frame_index"].size} frames, 0 lost' in summary


def test_track_default_output_and_calibration_and_annotation(tmp_path, capsys) -> None:
    video, truth = render(tmp_path, 'clip.mkv')
    annotated = tmp_path / 'annotated.avi'
    assert track_cli.main([str(video), '--calibrate-pivot', '--annotate-path', str(annotated)]) == 0
    table = read_measurements_csv(tmp_path / 'clip_tracked.csv')
    error = np.degrees(table['swing_angle_rad'] - truth['swing_angle_rad'])
    assert np.sqrt(np.mean(error ** 2)) < 0.3
    assert 'calibrated' in capsys.readouterr().out
    assert probe_video(annotated).frame_count == truth['frame_index'].size


def test_params_file_and_options_override_it(tmp_path, capsys) -> None:
    video, truth = render(tmp_path, 'clip.mkv')
    pivot = pivot_options(capsys)
    yaml_file = tmp_path / 'vision.yaml'
    yaml_file.write_text('/**:\n  ros__parameters:\n    detector: threshold\n'
                         '    threshold_polarity: bright\n    start_time_s: 100.0\n')
    out = tmp_path / 'a.csv'
    # The file says bright: nothing bright to find, every frame lost.
    assert track_cli.main([str(video), '--params', str(yaml_file), '-o', str(out), *pivot]) == 0
    assert np.all(np.isnan(read_measurements_csv(out)['swing_angle_rad']))
    # An option overrides the file; the file's start time stays (--force: a rerun).
    assert track_cli.main([str(video), '--params', str(yaml_file), '--threshold-polarity', 'dark',
                           '-o', str(out), '--force', *pivot]) == 0
    table = read_measurements_csv(out)
    assert np.all(np.isfinite(table['swing_angle_rad']))
    assert np.allclose(table['time_s'], 100.0 + truth['time_s'], atol=1e-3)


@pytest.mark.parametrize('config_file', sorted(CONFIG_DIR.glob('*.yaml')), ids=lambda p: p.name)
def test_shipped_parameter_files_are_valid(config_file) -> None:
    values = params.load_parameter_file(config_file)
    assert values, f'{config_file.name} sets no parameter'
    params.tracker_config({**params.defaults(), **values})


def test_there_are_shipped_parameter_files() -> None:
    assert len(list(CONFIG_DIR.glob('*.yaml'))) >= 2


@pytest.mark.parametrize('text, message', [
    ('not: [valid', 'not valid YAML'),
    ('- 1\n- 2\n', 'must map a node name'),
    ('/**:\n  params:\n    detector: hsv\n', "no 'ros__parameters'"),
    ('/**:\n  ros__parameters:\n    colour: red\n', "unknown parameter.*colour"),
    ('/**:\n  ros__parameters:\n    detector: magic\n', 'detector'),
    ('/**:\n  ros__parameters:\n    opening_px: 5.5\n', 'integer'),
    ('/**:\n  ros__parameters:\n    min_confidence: 2.0\n', r'min_confidence=2.0 must be in'),
    ('/**:\n  ros__parameters:\n    roi: [1, 2]\n', 'roi'),
])
def test_bad_parameter_files_are_refused(tmp_path, text, message) -> None:
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(SlungVisionError, match=message):
        params.load_parameter_file(path)


def test_every_tracker_option_reaches_the_config() -> None:
    # Each parameter of the 'track' scope changes the configuration it builds (so none
    # is silently ignored), except the ones the session uses (time, calibration, output).
    session_only = {'start_time_s', 'fps_fallback', 'annotate_path', 'calibrate_pivot',
                    'calibration_frames', 'background_frames', 'static_window_s', 'stabilise',
                    'pose_file'}
    changed_values = {
        'detector': 'hsv', 'threshold_method': 'fixed', 'threshold_polarity': 'bright',
        'threshold_level': 50.0, 'min_contrast': 40.0, 'hsv_lower': (1, 2, 3),
        'hsv_upper': (9, 250, 250), 'background_path': 'bg.png', 'background_difference': 12.0,
        'template_path': 't.png', 'template_min_score': 0.9, 'roi': (1, 2, 3, 4),
        'pivot_u_px': 3.0, 'pivot_v_px': 4.0, 'camera_view': 'side', 'angle_sign': -1,
        'opening_px': 7, 'edge_margin_px': 2, 'min_area_px': 40.0, 'max_area_px': 900.0,
        'expected_area_px': 500.0, 'expected_radius_px': 150.0, 'area_tolerance': 0.5,
        'shape_tolerance': 0.3,
        'radius_tolerance': 0.0, 'max_jump_px': 20.0, 'min_confidence': 0.5}
    # What each parameter needs beside it to be meaningful (its reference point).
    references = {'hsv_lower': {'detector': 'hsv'}, 'hsv_upper': {'detector': 'hsv'},
                  'background_path': {'detector': 'background'},
                  'background_difference': {'detector': 'background'},
                  'template_path': {'detector': 'template', 'template_path': 'x.png'},
                  'template_min_score': {'detector': 'template', 'template_path': 'x.png'},
                  'pivot_u_px': {'pivot_u_px': 1.0, 'pivot_v_px': 1.0},
                  'pivot_v_px': {'pivot_u_px': 1.0, 'pivot_v_px': 1.0}}
    names = {s.name for s in params.PARAMETERS if s.scope == 'track'} - session_only
    assert names == set(changed_values)
    for name, value in changed_values.items():
        reference = references.get(name, {})
        changed = params.tracker_config({**reference, name: value})
        assert changed != params.tracker_config(reference), name


def test_render_needs_one_trace_source(tmp_path, capsys) -> None:
    assert render_cli.main([str(tmp_path / 'x.mkv')]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('error: give exactly one of') and '\n' not in err


def test_render_case_from_the_simulation(tmp_path, capsys) -> None:
    video = tmp_path / 'case1.mkv'
    assert render_cli.main([str(video), '--case', '1', '--duration-s', '2', '--width', '320',
                            '--height', '240']) == 0
    truth = read_truth_csv(tmp_path / 'case1_truth.csv')
    assert truth['frame_index'].size == 61
    assert np.max(np.abs(truth['swing_angle_rad'])) > 0.0


def test_a_phone_recording_named_MOV_is_tracked(tmp_path, capsys) -> None:
    # The case: a .MOV was refused on its suffix though FFmpeg decodes it.
    video, truth = render(tmp_path, 'phone.MOV')
    options = pivot_options(capsys)
    out = tmp_path / 'phone_tracked.csv'
    assert track_cli.main([str(video), '-o', str(out), '--no-plot', *options]) == 0
    error = np.degrees(read_measurements_csv(out)['swing_angle_rad'] - truth['swing_angle_rad'])
    assert np.all(np.isfinite(error)) and np.sqrt(np.mean(error ** 2)) < 1.0


@pytest.mark.parametrize('argv, message', [
    (['missing.mkv', '--pivot-u-px', '1', '--pivot-v-px', '1'], 'does not exist'),
    (['{video}'], 'pivot pixel is not given'),
    (['{video}', '--pivot-u-px', '1'], 'give both'),
    (['{video}', '--pivot-u-px', '1', '--pivot-v-px', '1', '--roi', '1,2'], 'roi'),
    (['{video}', '--pivot-u-px', '1', '--pivot-v-px', '1', '--min-confidence', '3'],
     'min_confidence'),
    (['{video}', '--pivot-u-px', '1', '--pivot-v-px', '1', '--detector', 'magic'],
     'invalid choice'),
    (['{video}', '--pivot-u-px', '1', '--pivot-v-px', '1', '--detector', 'template'],
     'template_path'),
    (['{junk}', '--pivot-u-px', '1', '--pivot-v-px', '1'],
     'not a video FFmpeg decodes|no decodable'),
])
def test_track_errors_are_one_line_and_status_2(tmp_path, capsys, argv, message) -> None:
    video, _ = render(tmp_path, 'ok.mkv')
    junk = tmp_path / 'junk.mp4'
    junk.write_bytes(os.urandom(3000))
    capsys.readouterr()
    argv = [a.format(video=video, junk=junk) for a in argv]
    assert track_cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('error: ') and '\n' not in err and 'Traceback' not in err
    assert re.search(message, err), err


def test_console_script_exit_status_in_a_real_process(tmp_path) -> None:
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(p for p in sys.path if p)}
    done = subprocess.run([sys.executable, '-m', 'slung_vision.tools.track_cli',
                           str(tmp_path / 'none.mkv'), '--calibrate-pivot'],
                          capture_output=True, text=True, env=env, timeout=60)
    assert done.returncode == 2
    assert done.stderr.strip().startswith('error: video file') and 'Traceback' not in done.stderr
