#!/usr/bin/env python3
"""Recorder throughput and CPU, and player timing error, each beside its reference.

    source env.sh && python bench/bench_bag.py [--seconds 10] [--rate-hz 1000]

1. **Recorder**: the test publisher (tests/bag/stream_publisher.py) sends a LoadState
   and a WallForce at ``--rate-hz`` each (the simulator's 1 kHz stream) for
   ``--seconds``; the ``recorder`` records both, for each storage setting (mcap,
   mcap + zstd, sqlite3). Reported: drops (published - recorded, the target is 0),
   the recorder's CPU use over the stream [% of one core] and, side by side, the
   publisher's (the ratio recorder / publisher is the figure that travels between
   machines).
2. **Player**: the mcap bag of step 1 (2 x ``--rate-hz`` messages/s) is played at rate
   1 with /clock at 100 Hz; the player reports the lateness of each publish against
   its schedule. Reference: a bare ``time.sleep`` loop on the same schedule in this
   process, the floor any sleeping player sits on. Reported: p50/p99/max of both, and
   the as-fast-as-possible throughput [messages/s].
3. **Playback spacing** (moved here from tests/bag, where it failed at load 5 to 7): a
   200-message bag at 100 Hz, every third message 3 ms late, played at rate 1 and 2
   and recorded again. Reported: the Theil-Sen slope of replay time on recorded time
   against its target 1 / rate (within 0.5 %), and the median error of one spacing
   against half the recorded irregularity / rate. Always give the load average.

Exit status 0 when no setting dropped a message, 1 otherwise.
"""
from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT / 'tests'))
sys.path.insert(0, str(REPO_ROOT / 'tools'))
from ros_harness import RosGraph  # noqa: E402

from slung_sim.bag.reader import BagReader  # noqa: E402

PUBLISHER = REPO_ROOT / 'tests' / 'bag' / 'stream_publisher.py'
TOPICS = ('/slung/load_state', '/slung/wall_force')
SETTINGS = (('mcap', 'none'), ('mcap', 'zstd'), ('sqlite3', 'none'))
_PLAYER_REPORT = re.compile(r'played (\d+) messages in ([0-9.]+) s; timing error p50 '
                            r'([0-9.]+) ms, p99 ([0-9.]+) ms, max ([0-9.]+) ms')
_PLAYER_FAST = re.compile(r'played (\d+) messages in ([0-9.]+) s')


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far [s]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def measure_recorder(work: Path, storage: str, compression: str, rate_hz: float,
                     count: int) -> dict[str, float]:
    """Record one stream; return drops and CPU use of recorder and publisher."""
    graph = RosGraph(work / f'logs-{storage}-{compression}')
    graph.log_dir.mkdir(parents=True)
    bag = work / f'bag-{storage}-{compression}'
    try:
        recorder = graph.start('slung_sim', 'recorder', parameters={
            'output': str(bag), 'storage': storage, 'compression': compression,
            'topics': list(TOPICS)})
        recorder.wait_for_output('recording to ')
        publisher = graph.start_argv([sys.executable, str(PUBLISHER), 'stream', '--rate-hz',
                                      str(rate_hz), '--count', str(count)], 'publisher')
        publisher.wait_for_output(r'publishing \d+', timeout_s=60)
        start_wall = time.monotonic()
        start_recorder, start_publisher = cpu_seconds(recorder.pid), cpu_seconds(publisher.pid)
        publisher.wait_for_output(r'published \d+', timeout_s=count / rate_hz + 60)
        wall_s = time.monotonic() - start_wall
        recorder_cpu_s = cpu_seconds(recorder.pid) - start_recorder
        publisher_cpu_s = cpu_seconds(publisher.pid) - start_publisher
        publisher.wait_for_output('all acknowledged', timeout_s=60)
        recorder.stop(signal.SIGINT, timeout_s=30)
    finally:
        graph.close()
    with BagReader(bag) as reader:
        recorded = {t: reader.topics[t].message_count if t in reader.topics else 0
                    for t in TOPICS}
    return {
        'published': 2 * count, 'recorded': sum(recorded.values()),
        'drops': 2 * count - sum(recorded.values()),
        'recorder_cpu_percent': 100.0 * recorder_cpu_s / wall_s,
        'publisher_cpu_percent': 100.0 * publisher_cpu_s / wall_s,
        'bag': str(bag),
    }


def measure_player(work: Path, bag: str, as_fast_as_possible: bool = False
                   ) -> dict[str, float]:
    """Play ``bag`` at rate 1 (or as fast as possible); return what the player reports:
    lateness percentiles [ms], or the throughput [messages/s]."""
    graph = RosGraph(work / f'logs-player-{as_fast_as_possible}')
    graph.log_dir.mkdir(parents=True)
    try:
        player = graph.start('slung_sim', 'player', parameters={
            'bag': bag, 'rate': 1.0, 'clock_rate_hz': 100.0, 'start_delay_s': 0.0,
            'as_fast_as_possible': as_fast_as_possible})
        code = player.wait_for_exit(timeout_s=600)
        pattern = _PLAYER_FAST if as_fast_as_possible else _PLAYER_REPORT
        match = pattern.search(player.output())
        if code != 0 or match is None:
            raise RuntimeError(f'player failed ({code}):\n{player.output()}')
    finally:
        graph.close()
    result = {'messages': int(match.group(1)), 'seconds': float(match.group(2))}
    if not as_fast_as_possible:
        result.update(p50_ms=float(match.group(3)), p99_ms=float(match.group(4)),
                      max_ms=float(match.group(5)))
    return result


#: The timed bag of the playback-spacing figure: 100 Hz, every third message this late.
SPACING_NS: int = 10_000_000
IRREGULARITY_NS: int = 3_000_000


def measure_playback_spacing(work: Path, rate: float, count: int = 200) -> dict[str, float]:
    """Play a timed bag at ``rate`` into a recorder; return the slope of replay time on
    recorded time (target 1 / rate) and the median error of one spacing [s]."""
    from scipy.stats import theilslopes

    sys.path.insert(0, str(REPO_ROOT / 'tests' / 'bag'))
    from bag_samples import serialized_load_state

    from slung_sim.bag.reader import read_topic_arrays
    from slung_sim.bag.writer import BagWriter

    original = work / f'timed-{rate:g}'
    times = np.array([10**9 + SPACING_NS * k + (IRREGULARITY_NS if k % 3 == 1 else 0)
                      for k in range(count)])
    with BagWriter(original) as bag:
        bag.add_topic('/slung/load_state', 'slung_interfaces/msg/LoadState')
        for k, t in enumerate(times):
            bag.write('/slung/load_state', int(t), serialized_load_state(k, int(t)))
    replay = work / f'replay-{rate:g}'
    graph = RosGraph(work / f'logs-spacing-{rate:g}')
    graph.log_dir.mkdir(parents=True)
    try:
        recorder = graph.start('slung_sim', 'recorder', parameters={'output': str(replay)})
        recorder.wait_for_output('recording to ', timeout_s=120)
        player = graph.start('slung_sim', 'player', parameters={
            'bag': str(original), 'rate': rate,
            'wait_for_subscribers': ['/slung/load_state']})
        if player.wait_for_exit(timeout_s=120) != 0:
            raise RuntimeError(f'player failed:\n{player.output()}')
        recorder.stop(signal.SIGINT, timeout_s=30)
    finally:
        graph.close()
    replayed = read_topic_arrays(replay, '/slung/load_state')['log_time_ns']
    recorded_s = (times - times[0]) * 1e-9
    replay_s = (replayed - replayed[0]) * 1e-9
    # Theil-Sen: a burst the machine delayed does not tilt it as it tilts least squares.
    slope = float(theilslopes(replay_s, recorded_s)[0])
    spacing_error_s = np.abs(np.diff(replay_s) - np.diff(recorded_s) / rate)
    return {'slope': slope, 'median_spacing_error_s': float(np.median(spacing_error_s))}


def measure_sleep_floor(bag: str) -> dict[str, float]:
    """Lateness of a bare sleep loop on the bag's own schedule (no ROS) [ms]."""
    with BagReader(bag) as reader:
        times_ns = np.array([m.log_time_ns for m in reader.messages()])
    offsets_s = (times_ns - times_ns[0]) * 1e-9
    lateness_s = np.empty(offsets_s.size)
    origin = time.monotonic()
    for k, offset in enumerate(offsets_s):
        delay = origin + offset - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)
        lateness_s[k] = time.monotonic() - (origin + offset)
    p50, p99 = np.percentile(lateness_s * 1e3, [50.0, 99.0])
    return {'messages': int(offsets_s.size), 'p50_ms': float(p50), 'p99_ms': float(p99),
            'max_ms': float(lateness_s.max() * 1e3)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--rate-hz', type=float, default=1000.0)
    args = parser.parse_args(argv)
    count = round(args.seconds * args.rate_hz)
    failures = 0
    with tempfile.TemporaryDirectory(prefix='bench-bag-') as tmp:
        work = Path(tmp)
        results = {}
        print(f'recorder: LoadState + WallForce at {args.rate_hz:g} Hz each for '
              f'{args.seconds:g} s ({2 * count} messages)')
        for storage, compression in SETTINGS:
            result = measure_recorder(work, storage, compression, args.rate_hz, count)
            results[(storage, compression)] = result
            failures += result['drops'] != 0
            print(f'  {storage:7s} {compression:4s}: recorded {result["recorded"]} of '
                  f'{result["published"]}, drops {result["drops"]}; CPU recorder '
                  f'{result["recorder_cpu_percent"]:.1f} %, publisher '
                  f'{result["publisher_cpu_percent"]:.1f} % (ratio '
                  f'{result["recorder_cpu_percent"] / result["publisher_cpu_percent"]:.2f})',
                  flush=True)
        bag = results[('mcap', 'none')]['bag']
        player = measure_player(work, bag)
        floor = measure_sleep_floor(bag)
        print(f'player at rate 1, {player["messages"]} messages: lateness p50 '
              f'{player["p50_ms"]:.3f} ms, p99 {player["p99_ms"]:.3f} ms, max '
              f'{player["max_ms"]:.3f} ms')
        print(f'bare sleep loop, same schedule:      lateness p50 {floor["p50_ms"]:.3f} ms, '
              f'p99 {floor["p99_ms"]:.3f} ms, max {floor["max_ms"]:.3f} ms')
        print(f'player p99 / sleep-loop p99: {player["p99_ms"] / floor["p99_ms"]:.2f}')
        fast = measure_player(work, bag, as_fast_as_possible=True)
        print(f'player as fast as possible (no subscriber): {fast["messages"]} messages in '
              f'{fast["seconds"]:.3f} s, {fast["messages"] / fast["seconds"]:.0f} messages/s')
        print(f'playback spacing (load average {os.getloadavg()[0]:.2f}):')
        for rate in (1.0, 2.0):
            spacing = measure_playback_spacing(work, rate)
            slope_error = abs(spacing['slope'] * rate - 1.0)
            limit_s = 0.5 * IRREGULARITY_NS * 1e-9 / rate
            print(f'  rate {rate:g}: slope {spacing["slope"]:.5f} (target {1 / rate:.5f}, '
                  f'error {100 * slope_error:.3f} %, {"met" if slope_error <= 5e-3 else "MISSED"}'
                  f' at 0.5 %); median spacing error '
                  f'{spacing["median_spacing_error_s"] * 1e3:.3f} ms (limit {limit_s * 1e3:.2f} '
                  f'ms, {"met" if spacing["median_spacing_error_s"] < limit_s else "MISSED"})',
                  flush=True)
    print('drops: none' if not failures else f'drops in {failures} setting(s)')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
