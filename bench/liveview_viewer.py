#!/usr/bin/env python3
"""A Foxglove viewer for the benchmarks: one that reads everything, or one that stalls.

    python bench/liveview_viewer.py --address-from JOB_LOG --mode read|stall
                                    [--topics /slung/load_state,/slung/divergence]

It waits for the main job's ``live view: connect Foxglove to ws://...`` line in
``JOB_LOG`` (polled every 20 ms, so it connects as soon as the bridge serves), connects
with the protocol's subprotocol (the client of tests/liveview), and subscribes:

- ``read``: to every channel the bridge advertises, now and later, and reads every
  frame as it comes (a viewer that keeps up);
- ``stall``: to ``--topics`` only, then never reads its socket again, so the TCP
  buffers between it and the bridge fill and stay full (a frozen or suspended viewer).

It prints ``subscribed <topic> ...`` when it has subscribed, and at SIGTERM or SIGINT
the frames it read per topic, then exits 0. Keep-alive pings are off: a stalled viewer
would otherwise close itself after the ping timeout.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import re
import signal
import sys
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'tests' / 'liveview'))
from foxglove_client import open_client, parse_message_data, subscribe

_ADDRESS = re.compile(r'live view: connect Foxglove to ws://([0-9.]+):(\d+) ')


async def wait_for_address(log: Path, timeout_s: float) -> tuple[str, int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        text = log.read_text(errors='replace') if log.exists() else ''
        match = _ADDRESS.search(text)
        if match:
            return match.group(1), int(match.group(2))
        await asyncio.sleep(0.02)
    raise SystemExit(f'liveview_viewer: no live-view address in {log} within {timeout_s} s')


async def view(log: Path, mode: str, topics: set[str], timeout_s: float) -> Counter[str]:
    host, port = await wait_for_address(log, timeout_s)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    ws = await open_client(port, host, ping_interval=None)
    subscribed: dict[int, str] = {}     # subscription id -> topic
    wanted = topics if mode == 'stall' else None
    frames: Counter[str] = Counter()

    async def take_advertisement(message: dict) -> None:
        new = {channel['id']: channel['topic'] for channel in message['channels']
               if wanted is None or channel['topic'] in wanted}
        new = {cid: topic for cid, topic in new.items() if topic not in subscribed.values()}
        if new:
            first = len(subscribed) + 1
            ids = {first + k: cid for k, cid in enumerate(new)}
            await subscribe(ws, ids)
            subscribed.update({sid: new[cid] for sid, cid in ids.items()})
            print(f'subscribed {" ".join(new.values())} at {time.time():.3f}', flush=True)

    async def read() -> None:
        async for frame in ws:
            if isinstance(frame, str):
                message = json.loads(frame)
                if message.get('op') == 'advertise':
                    await take_advertisement(message)
            elif frame[:1] == b'\x02':
                continue   # a Time frame (the server's time capability)
            elif wanted is None or subscribed.keys():
                data = parse_message_data(frame)
                frames[subscribed.get(data.subscription_id, '?')] += 1
            if wanted is not None and wanted <= set(subscribed.values()):
                # From here on this viewer never reads: the socket's buffers fill.
                ws.transport.pause_reading()
                return

    reader = asyncio.ensure_future(read())
    stopped = asyncio.ensure_future(stop.wait())
    await asyncio.wait({reader, stopped}, return_when=asyncio.FIRST_COMPLETED)
    if reader.done() and wanted is not None:
        reader.result()
        await stopped
    reader.cancel()
    ws.transport.abort()
    return frames


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--address-from', type=Path, required=True,
                        help='the main job\'s log, where it prints the live-view address')
    parser.add_argument('--mode', choices=('read', 'stall'), required=True)
    parser.add_argument('--topics', default='/slung/load_state,/slung/divergence',
                        help='stall: the topics subscribed to (comma separated)')
    parser.add_argument('--timeout-s', type=float, default=120.0)
    args = parser.parse_args(argv)
    topics = {t for t in args.topics.split(',') if t}
    frames = asyncio.run(view(args.address_from, args.mode, topics, args.timeout_s))
    print(f'frames read: {dict(sorted(frames.items()))}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
