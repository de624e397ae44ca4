#!/usr/bin/env python3
"""How long live_view takes to stop on SIGINT, whatever its viewers do (target: 2 s).

    source env.sh && python bench/bench_liveview_stop.py [--viewers 50] [--stalled 10]

A live_view serves a LoadState stream published at 200 Hz; ``--viewers`` clients
subscribe to it, ``--stalled`` of them then never read again, and one TCP connection
never completes its WebSocket handshake (a port probe, a stalled tab: with the SDK's
server alone its stop never returned). Then SIGINT: reported are the time from the
signal to the process's exit, its exit status, and how many reading viewers saw close
code 1001. The figure is a wall-clock time on a shared machine: always give the load
average beside it (printed). Exit status 0 when the stop took under 2 s with status 0.
"""
from __future__ import annotations

import argparse
import asyncio
import os
import signal
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT / 'tests'))
sys.path.insert(0, str(REPO_ROOT / 'tests' / 'liveview'))
from foxglove_client import open_client, subscribe, wait_for_channels  # noqa: E402
from ros_harness import RosGraph  # noqa: E402
from websockets.exceptions import ConnectionClosed  # noqa: E402

TARGET_S = 2.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--viewers', type=int, default=50)
    parser.add_argument('--stalled', type=int, default=10)
    args = parser.parse_args(argv)
    from slung_interfaces.msg import LoadState
    from slung_sim.ros_common import qos

    with tempfile.TemporaryDirectory(prefix='bench-liveview-stop-') as tmp:
        graph = RosGraph(Path(tmp) / 'logs')
        graph.log_dir.mkdir(parents=True)
        try:
            states = graph.probe.node.create_publisher(LoadState, qos.LOAD_STATE_TOPIC,
                                                       qos.STATE_QOS)
            states.publish(LoadState())
            live_view = graph.start('slung_sim', 'live_view',
                                    parameters={'port': 0, 'discovery_period_s': 0.1})
            port = int(live_view.wait_for_output(
                r'serving .* on ws://127\.0\.0\.1:(\d+) ', timeout_s=120).group(1))
            publishing = threading.Event()
            publishing.set()

            def publish() -> None:
                step = 0
                while publishing.is_set():
                    message = LoadState()
                    message.step_index = step
                    states.publish(message)
                    step += 1
                    time.sleep(0.005)

            publisher = threading.Thread(target=publish, daemon=True)
            publisher.start()
            half_open = socket.create_connection(('127.0.0.1', port))

            async def session() -> tuple[float, int | None, list[int | None]]:
                readers, stalled = [], []
                for k in range(args.viewers):
                    ws = await open_client(port, ping_interval=None)
                    channels = await wait_for_channels(ws, {qos.LOAD_STATE_TOPIC},
                                                       timeout_s=120)
                    await subscribe(ws, {1: channels[qos.LOAD_STATE_TOPIC]['id']})
                    (stalled if k < args.stalled else readers).append(ws)
                await asyncio.sleep(2.0)
                for ws in stalled:
                    ws.transport.pause_reading()
                await asyncio.sleep(2.0)

                async def closed(ws) -> int | None:
                    try:
                        while True:
                            await ws.recv()
                    except ConnectionClosed:
                        return ws.close_code

                codes = asyncio.gather(*(closed(ws) for ws in readers))
                started = time.monotonic()
                live_view.popen.send_signal(signal.SIGINT)
                status = await asyncio.get_running_loop().run_in_executor(
                    None, lambda: live_view.popen.wait(timeout=60))
                elapsed = time.monotonic() - started
                return elapsed, status, await asyncio.wait_for(codes, 30)

            elapsed, status, codes = asyncio.run(session())
            publishing.clear()
            half_open.close()
        finally:
            graph.close()
    going_away = sum(code == 1001 for code in codes)
    print(f'load average {os.getloadavg()[0]:.2f}: SIGINT to exit {elapsed:.3f} s '
          f'(target {TARGET_S:g} s: {"met" if elapsed < TARGET_S else "MISSED"}), exit '
          f'status {status}; {args.viewers} viewers ({args.stalled} not reading) and a '
          f'half-open connection; {going_away} of {len(codes)} reading viewers saw close '
          'code 1001')
    return 0 if elapsed < TARGET_S and status == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
