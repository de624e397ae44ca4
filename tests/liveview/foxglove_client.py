"""A Foxglove WebSocket client for the tests, on the ``websockets`` package.

It speaks the protocol the live view serves (subprotocol ``foxglove.sdk.v1``, or its
older name ``foxglove.websocket.v1``): JSON text frames for the server's
``serverInfo``/``advertise`` and the client's ``subscribe``, binary ``MessageData``
frames (opcode 1, subscription id uint32, log time uint64 [ns], then the message's
bytes as the channel encodes them: CDR here) and binary ``Time`` frames (opcode 2,
the server's time uint64 [ns]; the ``time`` capability).
"""
from __future__ import annotations

import asyncio
import json
import struct
import time
from dataclasses import dataclass
from typing import Any

from websockets.asyncio.client import ClientConnection, connect

SUBPROTOCOL = 'foxglove.sdk.v1'
#: The same protocol's older name (``@foxglove/ws-protocol``'s constant).
LEGACY_SUBPROTOCOL = 'foxglove.websocket.v1'
#: Opcodes of the binary MessageData and Time frames.
MESSAGE_DATA = 0x01
TIME = 0x02


def is_message_data(frame: bytes | str) -> bool:
    """Whether a frame is a binary MessageData frame (not JSON, not Time)."""
    return isinstance(frame, bytes) and frame[:1] == bytes((MESSAGE_DATA,))


def parse_time(frame: bytes) -> int:
    """The time [ns] of a binary Time frame."""
    assert frame[0] == TIME, f'binary opcode {frame[0]:#x}, not Time'
    return struct.unpack_from('<Q', frame, 1)[0]


@dataclass(frozen=True)
class MessageData:
    """One binary MessageData frame."""

    subscription_id: int
    log_time_ns: int
    payload: bytes


def parse_message_data(frame: bytes) -> MessageData:
    """Split a binary frame into its fields (raises AssertionError on another opcode)."""
    assert frame[0] == MESSAGE_DATA, f'binary opcode {frame[0]:#x}, not MessageData'
    subscription_id, log_time_ns = struct.unpack_from('<IQ', frame, 1)
    return MessageData(subscription_id, log_time_ns, bytes(frame[13:]))


async def open_client(port: int, host: str = '127.0.0.1', subprotocol: str = SUBPROTOCOL,
                      **options: Any) -> ClientConnection:
    """Connect with the protocol's subprotocol; the server must have chosen it.
    ``options`` go to ``websockets``' ``connect`` (``ping_interval=None``: no keep-alive)."""
    ws = await connect(f'ws://{host}:{port}', subprotocols=[subprotocol], max_size=None,
                       open_timeout=20, **options)
    assert ws.subprotocol == subprotocol, ws.subprotocol
    return ws


async def wait_for_channels(ws: ClientConnection, topics: set[str],
                            timeout_s: float = 20.0) -> dict[str, dict[str, Any]]:
    """Read the server's advertisements until every topic of ``topics`` has a channel;
    return every advertised channel by topic."""
    channels: dict[str, dict[str, Any]] = {}
    deadline = time.monotonic() + timeout_s
    while not topics <= set(channels):
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise AssertionError(f'advertised {sorted(channels)}, not all of {sorted(topics)}')
        try:
            frame = await asyncio.wait_for(ws.recv(), remaining)
        except TimeoutError:
            continue
        if isinstance(frame, str):
            message = json.loads(frame)
            if message.get('op') == 'advertise':
                channels.update({c['topic']: c for c in message['channels']})
    return channels


async def subscribe(ws: ClientConnection, channel_ids: dict[int, int]) -> None:
    """Subscribe: ``{subscription id: channel id}``."""
    await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
        {'id': subscription_id, 'channelId': channel_id}
        for subscription_id, channel_id in channel_ids.items()]}))
