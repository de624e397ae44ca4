"""Encoder stream: the cost of one 1 kHz sample against the sample period and a bare parse.

The encoder node runs ``slung_sim.encoder.stream.EncoderStream`` on every line of a
1 kHz device (parsing, checks, the clock fit, the 11-sample rate fit) on its reader
thread; on a shared 2-core machine it must leave most of a core free. Side by side in
one run, over the same 20 s of lines with realistic arrival jitter: the whole stream,
and the bare parse (``LineFormat.parse``) as the floor. Reported: microseconds per
sample of each, their ratio, and the stream's share of the 1 ms period.
Target: the stream under 25 % of the sample period at 1 kHz.

Usage: ``source env.sh && python bench/bench_encoder.py``.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from slung_sim.encoder.emulator import device_samples
from slung_sim.encoder.lines import LineFormat
from slung_sim.encoder.stream import EncoderStream, EncoderStreamConfig

TARGET_SHARE = 0.25
ROUNDS = 5


def main() -> int:
    config = EncoderStreamConfig(counts_per_revolution=4096.0)
    t = np.linspace(0.0, 20.0, 200001)
    samples = device_samples(t, 0.4 * np.sin(4.4 * t), config.geometry(), 1000.0, 3.0, 80.0)
    lines = [f'{tu},{c}' for tu, c in zip(samples.device_time_us, samples.counts)]
    rng = np.random.default_rng(0)
    arrivals = 1e4 + samples.true_time_s + 2e-4 + rng.exponential(1e-3, len(lines))
    line_format = LineFormat()
    stream_us, parse_us = [], []
    for _ in range(ROUNDS):
        stream = EncoderStream(config)
        start = time.perf_counter()
        for line, arrival in zip(lines, arrivals):
            stream.push_line(line, arrival)
        stream.flush()
        stream_us.append((time.perf_counter() - start) / len(lines) * 1e6)
        start = time.perf_counter()
        for line in lines:
            line_format.parse(line)
        parse_us.append((time.perf_counter() - start) / len(lines) * 1e6)
    best_stream, best_parse = min(stream_us), min(parse_us)
    share = best_stream * 1e-6 / 1e-3
    print(f'{len(lines)} samples, best of {ROUNDS}: stream {best_stream:.1f} us/sample '
          f'(median {np.median(stream_us):.1f}), bare parse {best_parse:.1f} us/sample; '
          f'ratio {best_stream / best_parse:.1f}; {share:.1%} of the 1 kHz period '
          f'(target < {TARGET_SHARE:.0%}: {"met" if share < TARGET_SHARE else "MISSED"})')
    return 0 if share < TARGET_SHARE else 1


if __name__ == '__main__':
    sys.exit(main())
