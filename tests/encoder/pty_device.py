"""A serial encoder on a pseudo-terminal, for the node tests: known motion, bad lines.

Usage: ``pty_device.py LINK TRUTH.npz GO_FILE [options]``. It creates a pty, links
LINK to its slave, prints ``ready``, waits for GO_FILE to exist (the node has opened
the port), then sends ``<time_us>,<counts>`` lines at ``--rate-hz`` in real time for
the motion ``amplitude sin(2 pi f t)``, on a device clock ``offset + (1 + drift) t``.
It mixes in, as extra lines, garbage, count spikes and times going backwards, leaves a
gap, and can be unplugged and replugged (``--replug-at-s``: the master is closed, a
new pty made at the same LINK after ``--replug-pause-s``). The truth of every valid
line, in the order sent, goes to TRUTH.npz.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
import tty
from pathlib import Path

import numpy as np

from slung_sim.encoder.emulator import device_samples
from slung_sim.encoder.geometry import EncoderGeometry


def open_link(link: Path) -> tuple[int, int]:
    master, slave = os.openpty()
    tty.setraw(slave)
    if link.is_symlink() or link.exists():
        link.unlink()
    link.symlink_to(os.ttyname(slave))
    return master, slave


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('link', type=Path)
    parser.add_argument('truth', type=Path)
    parser.add_argument('go', type=Path)
    parser.add_argument('--duration-s', type=float, default=4.0)
    parser.add_argument('--rate-hz', type=float, default=1000.0)
    parser.add_argument('--counts-per-revolution', type=float, default=4096.0)
    parser.add_argument('--amplitude-rad', type=float, default=0.35)
    parser.add_argument('--frequency-hz', type=float, default=0.9)
    parser.add_argument('--clock-offset-s', type=float, default=12.345)
    parser.add_argument('--drift-ppm', type=float, default=150.0)
    parser.add_argument('--garbage-every', type=int, default=0)
    parser.add_argument('--spike-every', type=int, default=0)
    parser.add_argument('--backwards-every', type=int, default=0)
    parser.add_argument('--gap', type=float, nargs=2, default=None, metavar=('FROM_S', 'TO_S'))
    parser.add_argument('--hold-s', type=float, default=0.0,
                        help='hold the angle still at the start for this long')
    parser.add_argument('--rest-angle-rad', type=float, default=0.0,
                        help='the angle at rest, about which the load swings')
    parser.add_argument('--replug-at-s', type=float, default=None)
    parser.add_argument('--replug-pause-s', type=float, default=1.0)
    args = parser.parse_args()

    geometry = EncoderGeometry(args.counts_per_revolution)
    omega = 2.0 * math.pi * args.frequency_hz
    motion_t = np.linspace(0.0, args.duration_s, int(args.duration_s * 20000) + 1)
    moving = np.clip(motion_t - args.hold_s, 0.0, None)
    motion = args.rest_angle_rad + args.amplitude_rad * np.sin(omega * moving)
    samples = device_samples(motion_t, motion, geometry, args.rate_hz,
                             args.clock_offset_s, args.drift_ppm)
    true_rate = args.amplitude_rad * omega * np.cos(
        omega * np.clip(samples.true_time_s - args.hold_s, 0.0, None)) * (
        samples.true_time_s > args.hold_s)

    master, slave = open_link(args.link)
    print('ready', flush=True)
    while not args.go.exists():
        time.sleep(0.01)
    wall_start = time.time()
    start = time.monotonic()
    kept: list[int] = []
    sent_at: list[float] = []
    extras = {'garbage': 0, 'spikes': 0, 'backwards': 0}
    garbage = ['#boot', '12a,34', 'ERR overflow', '\x00\xff\xfe', '', '1,2,3,4,5']
    replugged = False
    resume = math.inf
    for k in range(samples.counts.size):
        t_true = samples.true_time_s[k] - samples.true_time_s[0]
        if args.gap and args.gap[0] <= t_true < args.gap[1]:
            continue
        if args.replug_at_s is not None and not replugged and t_true >= args.replug_at_s:
            os.close(master)
            os.close(slave)
            args.link.unlink()
            time.sleep(args.replug_pause_s)
            master, slave = open_link(args.link)
            replugged = True
            print('replugged', flush=True)
            resume = time.monotonic()
            continue
        if replugged and start + t_true < resume:
            continue   # sampled while unplugged: lost, as with a real device
        delay = start + t_true - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)
        lines = [f'{samples.device_time_us[k]},{samples.counts[k]}\n']
        if args.garbage_every and k % args.garbage_every == args.garbage_every // 2:
            lines.append(garbage[extras['garbage'] % len(garbage)] + '\n')
            extras['garbage'] += 1
        if (args.spike_every and k % args.spike_every == args.spike_every // 3
                and k + 1 < samples.counts.size):
            between = (samples.device_time_us[k] + samples.device_time_us[k + 1]) // 2
            lines.append(f'{between},{samples.counts[k] + 5000}\n')
            extras['spikes'] += 1
        if args.backwards_every and k % args.backwards_every == args.backwards_every // 4:
            lines.append(f'{samples.device_time_us[k] - 50000},{samples.counts[k]}\n')
            extras['backwards'] += 1
        os.write(master, ''.join(lines).encode('latin-1'))
        kept.append(k)
        sent_at.append(time.time())
    time.sleep(0.5)
    index = np.asarray(kept)
    np.savez(args.truth, true_stamp_s=wall_start + samples.true_time_s[index]
             - samples.true_time_s[0], angle_rad=samples.true_angle_rad[index],
             rate_rad_s=true_rate[index],
             device_time_s=samples.device_time_us[index] * 1e-6, sent_at_s=np.asarray(sent_at),
             resolution_rad=geometry.resolution_rad, garbage=extras['garbage'],
             spikes=extras['spikes'], backwards=extras['backwards'])
    print('done', flush=True)
    # Stay up (port open) until stopped, so the node sees no unplug at the end.
    try:
        while True:
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass
    finally:
        os.close(master)
        os.close(slave)
        args.link.unlink(missing_ok=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
