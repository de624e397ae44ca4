"""The live view's front door: every viewer connects here, the SDK's server sits behind.

The Foxglove SDK's WebSocket server (``foxglove.start_server``) is bound to a private
loopback port; :class:`ViewerGateway` listens on the public one and relays each
viewer's connection to it, once the viewer's HTTP upgrade request is complete. It does
what the SDK's server does not (measured with foxglove-sdk 0.30):

1. **Both subprotocol names.** The SDK accepts only ``foxglove.sdk.v1`` and answers a
   viewer offering ``foxglove.websocket.v1`` (the name of ``@foxglove/ws-protocol``'s
   own constant and of older viewers; the protocol is the same) with HTTP 400 and a body
   about a missing header. The gateway rewrites the offered name for the SDK and the
   chosen one back in the response; a request offering neither gets 400 with a body
   naming both.
2. **A stop that returns.** A TCP connection that never completes its handshake (a port
   probe, a stalled tab) made the SDK's ``stop`` hang; here it never reaches the SDK,
   and is dropped after ``handshake_timeout_s``. :meth:`ViewerGateway.stop` closes
   every viewer within ``stop_timeout_s`` whatever the viewer does (a reader that
   stopped reading, 50 of them), then the SDK's server has only closed connections left.
3. **A close code.** The SDK's close frame carries no status code (clients see 1005);
   at the stop each viewer gets a close frame with 1001 (going away) and a reason,
   sent at a frame boundary (the server-to-viewer stream is relayed frame by frame).

The viewer-to-server direction is relayed byte for byte (viewer frames are masked and
need no look). A viewer that does not read stops its own relay only; the SDK's backlog
per viewer then drops its oldest messages, as without the gateway. Pure: asyncio, no
rclpy; its event loop runs in one thread of its own.
"""
from __future__ import annotations

import asyncio
import contextlib
import socket
import struct
import threading
from dataclasses import dataclass, field

#: The subprotocol the SDK serves, and the older name of the same protocol.
SDK_SUBPROTOCOL: str = 'foxglove.sdk.v1'
LEGACY_SUBPROTOCOL: str = 'foxglove.websocket.v1'
SUBPROTOCOLS: tuple[str, ...] = (SDK_SUBPROTOCOL, LEGACY_SUBPROTOCOL)
#: Close code and reason sent to every viewer at the stop (RFC 6455: going away).
CLOSE_GOING_AWAY: int = 1001
CLOSE_REASON: bytes = b'live_view stopped'
#: Longest HTTP request or response head relayed [bytes].
MAX_HEAD_BYTES: int = 16384
_HEAD_END = b'\r\n\r\n'
_OPCODE_CLOSE = 0x8


class GatewayError(OSError):
    """The gateway cannot listen (the port is in use, say)."""


def close_frame(code: int = CLOSE_GOING_AWAY, reason: bytes = CLOSE_REASON) -> bytes:
    """A server-to-client close frame (unmasked) with ``code`` and ``reason``."""
    payload = struct.pack('!H', code) + reason[:123]
    return bytes((0x80 | _OPCODE_CLOSE, len(payload))) + payload


def split_head(head: bytes) -> tuple[str, list[tuple[str, str]]]:
    """An HTTP head as its first line and its header fields (name, value)."""
    lines = head.decode('latin-1').split('\r\n')
    fields = []
    for line in lines[1:]:
        if ':' in line:
            name, _, value = line.partition(':')
            fields.append((name.strip(), value.strip()))
    return lines[0], fields


def join_head(first_line: str, fields: list[tuple[str, str]]) -> bytes:
    return ('\r\n'.join([first_line, *(f'{n}: {v}' for n, v in fields)]) + '\r\n\r\n'
            ).encode('latin-1')


def offered_subprotocols(fields: list[tuple[str, str]]) -> list[str]:
    """The subprotocols a client's request offers, in its order."""
    offered: list[str] = []
    for name, value in fields:
        if name.lower() == 'sec-websocket-protocol':
            offered += [part.strip() for part in value.split(',') if part.strip()]
    return offered


def with_subprotocol(fields: list[tuple[str, str]], protocol: str) -> list[tuple[str, str]]:
    """``fields`` with the one subprotocol ``protocol`` in place of whatever was there."""
    kept = [(n, v) for n, v in fields if n.lower() != 'sec-websocket-protocol']
    return [*kept, ('Sec-WebSocket-Protocol', protocol)]


def bad_request(reason: str) -> bytes:
    body = reason.encode('utf-8') + b'\n'
    return (b'HTTP/1.1 400 Bad Request\r\nContent-Type: text/plain; charset=utf-8\r\n'
            b'Connection: close\r\nContent-Length: ' + str(len(body)).encode() + b'\r\n\r\n'
            + body)


async def read_frame(reader: asyncio.StreamReader) -> bytes:
    """One whole WebSocket frame (header and payload) from ``reader``.

    Raises
    ------
    asyncio.IncompleteReadError
        When the stream ends inside a frame.
    """
    header = await reader.readexactly(2)
    length = header[1] & 0x7F
    extended = b''
    if length == 126:
        extended = await reader.readexactly(2)
        length = struct.unpack('!H', extended)[0]
    elif length == 127:
        extended = await reader.readexactly(8)
        length = struct.unpack('!Q', extended)[0]
    mask = await reader.readexactly(4) if header[1] & 0x80 else b''
    return header + extended + mask + await reader.readexactly(length)


@dataclass(eq=False)   # held in a set, by identity
class _Viewer:
    """One relayed connection."""

    client: asyncio.StreamWriter
    upstream: asyncio.StreamWriter | None = None
    #: The relay's two pumps, once the handshake is through.
    tasks: list[asyncio.Future[None]] = field(default_factory=list)
    #: The task handling the connection.
    handler: asyncio.Task[None] | None = None


class ViewerGateway:
    """Listen on ``host:port`` and relay each viewer to the SDK's server on
    ``127.0.0.1:upstream_port`` (see the module docstring).

    Parameters
    ----------
    host, port : str, int
        The public address; port 0 picks a free one (:attr:`port` tells which).
    upstream_port : int
        The SDK server's loopback port.
    handshake_timeout_s : float
        A connection whose upgrade request is not complete by then is dropped [s].
    """

    def __init__(self, host: str, port: int, upstream_port: int,
                 handshake_timeout_s: float = 5.0) -> None:
        self._upstream_port = upstream_port
        self._handshake_timeout_s = handshake_timeout_s
        self._viewers: set[_Viewer] = set()
        self._stopping = False
        try:
            self._socket = socket.create_server((host, port), reuse_port=False)
        except OSError as exc:
            raise GatewayError(exc.errno, f'cannot listen on {host}:{port}: '
                                          f'{exc.strerror}') from exc
        self.port: int = self._socket.getsockname()[1]
        self._loop = asyncio.new_event_loop()
        self._server: asyncio.base_events.Server | None = None
        ready = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(ready,),
                                        name='live_view_gateway', daemon=True)
        self._thread.start()
        ready.wait(timeout=10.0)

    @property
    def viewer_count(self) -> int:
        """Connections relayed now (handshakes in progress included)."""
        return len(self._viewers)

    def _run(self, ready: threading.Event) -> None:
        asyncio.set_event_loop(self._loop)

        async def serve() -> None:
            self._server = await asyncio.start_server(self._handle, sock=self._socket,
                                                      limit=MAX_HEAD_BYTES * 4)
            ready.set()

        self._loop.run_until_complete(serve())
        self._loop.run_forever()
        self._loop.close()

    # -- one viewer -------------------------------------------------------------------
    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter,
                      ) -> None:
        viewer = _Viewer(writer, handler=asyncio.current_task())
        self._viewers.add(viewer)
        try:
            await self._relay(viewer, reader)
        except (TimeoutError, OSError, asyncio.IncompleteReadError,
                asyncio.LimitOverrunError, ValueError):
            pass   # a viewer that went, or sent no HTTP: its connection ends
        finally:
            self._viewers.discard(viewer)
            # What is queued (the server's reply to a viewer's close) still goes out, for
            # a second at most; then the connection is cut (a viewer that does not read).
            for stream in (viewer.client, viewer.upstream):
                if stream is not None:
                    stream.close()
            with contextlib.suppress(Exception):
                await asyncio.wait_for(viewer.client.wait_closed(), 1.0)
            for stream in (viewer.client, viewer.upstream):
                if stream is not None:
                    stream.transport.abort()

    async def _relay(self, viewer: _Viewer, reader: asyncio.StreamReader) -> None:
        head = await asyncio.wait_for(reader.readuntil(_HEAD_END), self._handshake_timeout_s)
        first_line, fields = split_head(head)
        offered = offered_subprotocols(fields)
        chosen = next((p for p in offered if p in SUBPROTOCOLS), None)
        if chosen is None:
            viewer.client.write(bad_request(
                f'offer the WebSocket subprotocol {SDK_SUBPROTOCOL} or {LEGACY_SUBPROTOCOL} '
                f'(offered: {", ".join(offered) or "none"})'))
            await viewer.client.drain()
            return
        up_reader, up_writer = await asyncio.wait_for(
            asyncio.open_connection('127.0.0.1', self._upstream_port,
                                    limit=MAX_HEAD_BYTES * 4), self._handshake_timeout_s)
        viewer.upstream = up_writer
        up_writer.write(join_head(first_line, with_subprotocol(fields, SDK_SUBPROTOCOL)))
        response = await asyncio.wait_for(up_reader.readuntil(_HEAD_END),
                                          self._handshake_timeout_s)
        status_line, response_fields = split_head(response)
        if ' 101 ' in f'{status_line} ' and chosen != SDK_SUBPROTOCOL:
            response = join_head(status_line, with_subprotocol(response_fields, chosen))
        viewer.client.write(response)
        await viewer.client.drain()
        if self._stopping:
            return
        upward = asyncio.ensure_future(self._pump_up(reader, up_writer))
        downward = asyncio.ensure_future(self._pump_down(viewer, up_reader))
        viewer.tasks = [upward, downward]
        await asyncio.wait(viewer.tasks, return_when=asyncio.FIRST_COMPLETED)
        for task in viewer.tasks:
            task.cancel()

    @staticmethod
    async def _pump_up(reader: asyncio.StreamReader, upstream: asyncio.StreamWriter) -> None:
        with contextlib.suppress(OSError):
            while data := await reader.read(65536):
                upstream.write(data)
                await upstream.drain()

    async def _pump_down(self, viewer: _Viewer, upstream: asyncio.StreamReader) -> None:
        with contextlib.suppress(OSError, asyncio.IncompleteReadError):
            while not self._stopping:
                frame = await read_frame(upstream)
                if frame[0] & 0x0F == _OPCODE_CLOSE and len(frame) <= 2:
                    frame = close_frame()   # the SDK's close has no code: say why
                # write() queues the whole frame at once: a close frame queued later
                # always starts at a frame boundary.
                viewer.client.write(frame)
                await viewer.client.drain()

    # -- stop -------------------------------------------------------------------------
    def stop(self, timeout_s: float = 1.5) -> int:
        """Close every viewer (a close frame with 1001 where the stream allows it) and
        stop listening, within ``timeout_s`` whatever the viewers do; return how many
        connections were closed. Idempotent."""
        if self._stopping or not self._thread.is_alive():
            return 0
        future = asyncio.run_coroutine_threadsafe(self._close_all(timeout_s * 0.6),
                                                  self._loop)
        closed = 0
        with contextlib.suppress(Exception):
            closed = future.result(timeout=timeout_s)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=max(timeout_s * 0.3, 0.2))
        with contextlib.suppress(OSError):
            self._socket.close()
        return closed

    async def _close_all(self, grace_s: float) -> int:
        self._stopping = True
        if self._server is not None:
            self._server.close()
        viewers = list(self._viewers)
        for viewer in viewers:
            # The relays end first (at an await: never inside a frame, which write()
            # queues whole), so that nothing follows the close frame.
            for task in viewer.tasks:
                task.cancel()
        await asyncio.sleep(0)
        for viewer in viewers:
            if viewer.tasks:   # past the handshake: a WebSocket, which gets a close frame
                with contextlib.suppress(OSError, RuntimeError):
                    viewer.client.write(close_frame())
        if viewers:
            await asyncio.wait([asyncio.ensure_future(self._flush(v.client)) for v in viewers],
                               timeout=grace_s)
        for viewer in viewers:
            for stream in (viewer.client, viewer.upstream):
                if stream is not None:
                    stream.transport.abort()
            for task in viewer.tasks:
                task.cancel()
        handlers = [v.handler for v in viewers if v.handler is not None]
        if handlers:
            await asyncio.wait(handlers, timeout=0.2)
        return len(viewers)

    @staticmethod
    async def _flush(stream: asyncio.StreamWriter) -> None:
        with contextlib.suppress(OSError, RuntimeError):
            await stream.drain()


__all__ = ['CLOSE_GOING_AWAY', 'LEGACY_SUBPROTOCOL', 'SDK_SUBPROTOCOL', 'SUBPROTOCOLS',
           'GatewayError', 'ViewerGateway', 'close_frame', 'read_frame']
