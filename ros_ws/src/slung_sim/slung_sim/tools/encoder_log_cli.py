"""``slung-encoder-log``: the encoder log (or live device lines) of a simulated motion.

Examples::

    # the log a gimbal encoder would have written during Case 4, its clock 0.25 s ahead
    slung-encoder-log out/case4_encoder.csv --case 4 --duration-s 20 --clock-offset-s 0.25
    # a device on a pseudo-terminal, in real time, for the encoder node to read
    slung-encoder-log out/case4_encoder.csv --case 4 --serve-pty /tmp/slung_encoder

The motion is the paper's case N simulated on a preset exactly as ``slung-render
--case N`` simulates it, so a rendered video and this log show the same motion: the
video on the truth's clock from 0, the log on a device clock that reads
``clock_offset_s + (1 + drift_ppm 1e-6) t``. The log is ``time_us,counts`` (the node's
default line format under a header; see ``slung_sim.encoder.csv_log``). With
``--serve-pty LINK`` the same lines are also written, at their own pace, to a
pseudo-terminal whose path is linked at LINK, as a USB encoder would send them.
"""
from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from slung_sim.encoder.csv_log import write_encoder_log
from slung_sim.encoder.emulator import DeviceSamples, device_samples
from slung_sim.encoder.geometry import EncoderGeometry
from slung_sim.encoder.lines import format_default_line
from slung_sim.errors import SlungSimError
from slung_sim.output_files import check_outputs, link_atomically, replacing, same_file
from slung_sim.ros_common.cli import OneLineParser, run_cli


def build_parser() -> OneLineParser:
    """The argument parser of slung-encoder-log."""
    parser = OneLineParser(prog='slung-encoder-log', description=__doc__.split('\n\n')[0])
    parser.add_argument('output', metavar='OUT.csv', help='encoder log to write')
    parser.add_argument('--case', type=int, required=True, metavar='N',
                        help='simulate case N (1 to 4) of slung_sim.physics')
    parser.add_argument('--preset', help='preset name or parameter file (default: the '
                        'built-in defaults, as slung-render)')
    parser.add_argument('--duration-s', type=float, help='run length [s] (default: the '
                        'preset\'s)')
    parser.add_argument('--counts-per-revolution', type=float, default=4096.0,
                        help='encoder counts per turn [counts/rev]')
    parser.add_argument('--sign', type=int, default=1, choices=(1, -1),
                        help='-1: counts increase toward -y')
    parser.add_argument('--zero-offset-counts', type=float, default=0.0,
                        help='counts at zero angle [counts]')
    parser.add_argument('--sample-rate-hz', type=float, default=1000.0,
                        help='samples per device second [1/s]')
    parser.add_argument('--clock-offset-s', type=float, default=0.0,
                        help='device time at the motion\'s time 0 [s]')
    parser.add_argument('--drift-ppm', type=float, default=0.0,
                        help='device clock rate error [ppm], positive = fast')
    parser.add_argument('--serve-pty', metavar='LINK',
                        help='also send the lines in real time on a pseudo-terminal '
                             'linked at LINK (a file there is refused unless --force; '
                             'a stale link to a pseudo-terminal is replaced)')
    parser.add_argument('--force', action='store_true',
                        help='replace a log (and a file at LINK) that exists')
    return parser


def is_stale_pty_link(path: Path) -> bool:
    """Whether ``path`` is a link to a pseudo-terminal, as ``--serve-pty`` leaves when it
    is killed: replacing it loses nothing."""
    return path.is_symlink() and os.readlink(path).startswith('/dev/pts/')


def simulated_case(case: int, preset: str | None, duration_s: float | None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """``(time_s, swing_angle_rad)`` of case ``case`` on ``preset`` (None: defaults)."""
    from slung_sim.physics import cases
    from slung_sim.physics.pendulum import integrate
    trajectory = integrate.simulate(cases.case_on_preset(case, preset, duration_s))
    if not trajectory.ok:
        print(f'note: case {case} stopped early at {trajectory.end_time_s:.3f} s '
              f'({trajectory.message})', file=sys.stderr)
    return trajectory.time_s, trajectory.swing_angle_rad


def serve_pty(link: Path, samples: DeviceSamples, sample_rate_hz: float) -> None:
    """Send ``samples`` as lines on a new pseudo-terminal linked at ``link``, in real
    time (sample k at ``k / sample_rate_hz`` after the start)."""
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    slave_path = os.ttyname(slave)
    link_atomically(link, slave_path)   # checked by check_outputs before
    print(f'{link} -> {slave_path}: sending {samples.counts.size} lines at '
          f'{sample_rate_hz:g} Hz', flush=True)
    os.set_blocking(master, False)
    dropped = 0
    start = time.monotonic()
    try:
        for index, (time_us, counts) in enumerate(zip(samples.device_time_us,
                                                      samples.counts)):
            delay = start + index / sample_rate_hz - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            try:
                os.write(master, format_default_line(time_us, counts).encode('ascii'))
            except BlockingIOError:
                dropped += 1   # nobody reading: a device's lines are lost, not held

        print(f'{link}: done ({dropped} lines dropped while nobody read them)', flush=True)
    finally:
        link.unlink(missing_ok=True)
        os.close(master)
        os.close(slave)


def _main(argv: Sequence[str] | None) -> int:
    arguments = build_parser().parse_args(argv)
    if arguments.duration_s is not None and not (math.isfinite(arguments.duration_s)
                                                 and arguments.duration_s > 0.0):
        raise SlungSimError(f'--duration-s={arguments.duration_s!r} must be > 0')
    output = Path(arguments.output)
    outputs = [output]
    if arguments.serve_pty:
        link = Path(arguments.serve_pty)
        if is_stale_pty_link(link) and not same_file(link, output):
            link.unlink()
        outputs.append(link)
    inputs = [arguments.preset] if arguments.preset and Path(arguments.preset).is_file() \
        else []
    check_outputs(outputs, inputs, force=arguments.force)
    geometry = EncoderGeometry(arguments.counts_per_revolution, arguments.sign,
                               arguments.zero_offset_counts)
    time_s, angle_rad = simulated_case(arguments.case, arguments.preset, arguments.duration_s)
    samples = device_samples(time_s, angle_rad, geometry, arguments.sample_rate_hz,
                             arguments.clock_offset_s, arguments.drift_ppm)
    comments = (
        (f'slung-encoder-log: case {arguments.case}, {arguments.counts_per_revolution:g} '
         f'counts/rev, sign {arguments.sign}, zero {arguments.zero_offset_counts:g} counts'),
        (f'device clock = {arguments.clock_offset_s!r} s + (1 + {arguments.drift_ppm!r} '
         'ppm) x motion time'))
    with replacing(output) as partial:
        write_encoder_log(partial, samples.device_time_us, samples.counts, comments=comments)
    resolution = math.degrees(geometry.resolution_rad)
    print(f'{output}: {samples.counts.size} samples at {arguments.sample_rate_hz:g} Hz, '
          f'{resolution:.4f} deg per count, device time {samples.device_time_us[0] * 1e-6:.6f}'
          f' .. {samples.device_time_us[-1] * 1e-6:.6f} s')
    if arguments.serve_pty:
        serve_pty(Path(arguments.serve_pty), samples, arguments.sample_rate_hz)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``slung-encoder-log``."""
    return run_cli(_main, argv)


if __name__ == '__main__':
    sys.exit(main())
