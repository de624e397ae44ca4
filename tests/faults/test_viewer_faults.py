"""Issue 25, items 18-22: the live view and the viewers a tunnel night brings.

The gateway (``slung_sim.liveview.gateway``) is tested in this process in front of a
real SDK server (the foxglove package, no ROS): both subprotocol names, a clear 400,
a half-open TCP connection, a reader that stopped reading and 50 viewers at the stop,
the close code. Then the live_view node as a process: a SIGINT with a half-open
connection and a stalled viewer, the ``time`` capability and one clock for every
channel's log time.
"""
from __future__ import annotations

import asyncio
import json
import socket
import struct
import sys
import threading
from pathlib import Path

import pytest

foxglove = pytest.importorskip('foxglove')
from foxglove.websocket import Capability  # noqa: E402
from websockets.exceptions import ConnectionClosed  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'liveview'))
from foxglove_client import (  # noqa: E402
    LEGACY_SUBPROTOCOL,
    SUBPROTOCOL,
    is_message_data,
    open_client,
    parse_message_data,
    parse_time,
    subscribe,
    wait_for_channels,
)

from slung_sim.liveview.gateway import CLOSE_GOING_AWAY, ViewerGateway  # noqa: E402


@pytest.fixture
def sdk_behind_gateway():
    """An SDK server with one channel logging 2 kB messages from a thread, and the
    gateway in front of it."""
    context = foxglove.Context()
    server = foxglove.start_server(host='127.0.0.1', port=0, context=context,
                                   capabilities=[Capability.Time])
    channel = foxglove.Channel('/stream', message_encoding='raw', context=context,
                               schema=foxglove.Schema(name='raw', encoding='', data=b''))
    gateway = ViewerGateway('127.0.0.1', 0, server.port, handshake_timeout_s=30.0)
    stop = threading.Event()

    def log_forever() -> None:
        k = 0
        while not stop.wait(0.01):
            channel.log(bytes(2048), log_time=k)
            k += 1

    logger = threading.Thread(target=log_forever, daemon=True)
    logger.start()
    try:
        yield gateway, server
    finally:
        stop.set()
        logger.join(timeout=5)
        gateway.stop()
        server.stop()


async def read_until_closed(ws) -> int | None:
    try:
        while True:
            await ws.recv()
    except ConnectionClosed:
        return ws.close_code


@pytest.mark.parametrize('subprotocol', [SUBPROTOCOL, LEGACY_SUBPROTOCOL])
def test_both_subprotocol_names_are_served(sdk_behind_gateway, subprotocol):
    gateway, _ = sdk_behind_gateway

    async def session():
        ws = await open_client(gateway.port, subprotocol=subprotocol)
        info = json.loads(await ws.recv())
        channels = await wait_for_channels(ws, {'/stream'})
        await subscribe(ws, {7: channels['/stream']['id']})
        while True:
            frame = await asyncio.wait_for(ws.recv(), 20)
            if is_message_data(frame):
                await ws.close()
                return info, parse_message_data(frame)

    info, data = asyncio.run(session())
    assert info['op'] == 'serverInfo' and 'time' in info['capabilities']   # item 19
    assert data.subscription_id == 7 and data.payload == bytes(2048)


def test_a_request_offering_neither_name_gets_a_400_naming_both(sdk_behind_gateway):
    gateway, _ = sdk_behind_gateway
    with socket.create_connection(('127.0.0.1', gateway.port), timeout=20) as raw:
        raw.sendall(b'GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade'
                    b'\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n'
                    b'Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: chat\r\n\r\n')
        reply = b''
        while chunk := raw.recv(4096):
            reply += chunk
    assert reply.startswith(b'HTTP/1.1 400 ')
    assert SUBPROTOCOL.encode() in reply and LEGACY_SUBPROTOCOL.encode() in reply
    assert b'offered: chat' in reply


def test_the_stop_closes_every_viewer_whatever_it_does(sdk_behind_gateway):
    """A half-open TCP connection, 10 viewers that stopped reading and 40 that read:
    the stop returns, every connection is closed, the readers see close code 1001."""
    gateway, server = sdk_behind_gateway
    half_open = [socket.create_connection(('127.0.0.1', gateway.port)) for _ in range(2)]
    half_open[1].sendall(b'GET / HTTP/1.1\r\nHost: x\r\n')   # never finished

    async def session():
        readers, stalled = [], []
        for k in range(50):
            ws = await open_client(gateway.port, ping_interval=None)
            channels = await wait_for_channels(ws, {'/stream'})
            await subscribe(ws, {1: channels['/stream']['id']})
            (stalled if k < 10 else readers).append(ws)
        for ws in stalled:
            ws.transport.pause_reading()          # never reads again: buffers fill
        await asyncio.sleep(0.5)
        codes = asyncio.gather(*(read_until_closed(ws) for ws in readers))
        closed = await asyncio.get_running_loop().run_in_executor(None, gateway.stop)
        return closed, await asyncio.wait_for(codes, 20)

    closed, codes = asyncio.run(session())
    assert closed == 52
    assert codes == [CLOSE_GOING_AWAY] * 40
    for raw in half_open:
        raw.settimeout(20)
        assert raw.recv(1) == b''   # the gateway closed it
        raw.close()
    server.stop()   # the SDK has only closed connections left: returns


def test_the_sdks_close_without_a_code_reaches_the_viewer_with_one():
    from slung_sim.liveview.gateway import close_frame
    frame = close_frame()
    assert frame[0] == 0x88 and struct.unpack('!H', frame[2:4])[0] == CLOSE_GOING_AWAY


# ----- the node -------------------------------------------------------------------

def _node_tests_available() -> bool:
    try:
        import slung_interfaces.msg  # noqa: F401
    except ImportError:
        return False
    return True


node_test = pytest.mark.skipif(not _node_tests_available(),
                               reason='needs the built workspace: source env.sh')


def start_live_view(ros_graph):
    process = ros_graph.start('slung_sim', 'live_view',
                              parameters={'port': 0, 'discovery_period_s': 0.1})
    match = process.wait_for_output(r'serving .* on ws://127\.0\.0\.1:(\d+) ', timeout_s=60)
    return process, int(match.group(1))


@node_test
@pytest.mark.ros
def test_sigint_stops_the_live_view_with_a_half_open_socket_and_a_stalled_viewer(ros_graph):
    # Item 20: the SDK's stop never returned, and the main job killed it after 10 s.
    from slung_interfaces.msg import LoadState
    from slung_sim.ros_common import qos

    states = ros_graph.probe.node.create_publisher(LoadState, qos.LOAD_STATE_TOPIC,
                                                   qos.STATE_QOS)
    states.publish(LoadState())
    live_view, port = start_live_view(ros_graph)
    half_open = socket.create_connection(('127.0.0.1', port))
    loop = asyncio.new_event_loop()
    try:
        async def stalled_viewer():
            ws = await open_client(port, ping_interval=None)
            channels = await wait_for_channels(ws, {qos.LOAD_STATE_TOPIC}, timeout_s=60)
            await subscribe(ws, {1: channels[qos.LOAD_STATE_TOPIC]['id']})
            ws.transport.pause_reading()
            return ws

        reader = loop.run_until_complete(open_client(port))
        loop.run_until_complete(stalled_viewer())
        ros_graph.probe.spin_until(lambda: 'a viewer subscribed' in live_view.output(), 60,
                                   'the bridge to subscribe')
        assert live_view.stop(timeout_s=10) == 0, live_view.output()
        code = loop.run_until_complete(asyncio.wait_for(read_until_closed(reader), 20))
        assert code == CLOSE_GOING_AWAY   # item 22: not 1005
    finally:
        loop.close()
        half_open.close()
    output = live_view.output()
    assert 'Traceback' not in output and 'did not stop' not in output, output


@node_test
@pytest.mark.ros
def test_every_channel_is_logged_on_the_runs_clock_which_is_broadcast(ros_graph):
    # Item 19: a state stamped 0 was logged at the wall clock, and /diagnostics at the
    # clock each publisher chose.
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from slung_interfaces.msg import LoadState
    from slung_sim.ros_common import qos

    probe = ros_graph.probe
    states = probe.node.create_publisher(LoadState, qos.LOAD_STATE_TOPIC, qos.STATE_QOS)
    diagnostics = probe.node.create_publisher(DiagnosticArray, '/diagnostics',
                                              qos.STATUS_QOS)
    states.publish(LoadState())
    wall = DiagnosticArray()
    wall.header.stamp = probe.node.get_clock().now().to_msg()   # wall time, as wall_aero
    wall.status = [DiagnosticStatus(name='wall_aero: forces')]
    diagnostics.publish(wall)
    _, port = start_live_view(ros_graph)

    async def session():
        ws = await open_client(port)
        try:
            channels = await wait_for_channels(ws, {qos.LOAD_STATE_TOPIC, '/diagnostics'},
                                               timeout_s=60)
            await subscribe(ws, {1: channels[qos.LOAD_STATE_TOPIC]['id'],
                                 2: channels['/diagnostics']['id']})
            got: dict[int, list[int]] = {1: [], 2: []}
            times: list[int] = []
            step = 0
            while not (got[1] and got[2] and times):
                state = LoadState()
                state.step_index = step
                state.header.stamp.sec, state.header.stamp.nanosec = divmod(step, 1000)
                state.header.stamp.nanosec *= 1_000_000
                states.publish(state)
                if step % 20 == 0:
                    diagnostics.publish(wall)
                step += 1
                probe.executor.spin_once(timeout_sec=0.0)
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.01)
                except TimeoutError:
                    continue
                if is_message_data(frame):
                    data = parse_message_data(frame)
                    got[data.subscription_id].append(data.log_time_ns)
                elif isinstance(frame, bytes):
                    times.append(parse_time(frame))
                assert step < 20000, 'nothing forwarded'
            return got, times
        finally:
            await ws.close()

    got, times = asyncio.run(session())
    run_end_ns = 20 * 10**9   # every state is stamped below 20 s of run time
    assert all(0 <= t < run_end_ns for t in got[1]), got[1][:5]
    assert all(0 <= t < run_end_ns for t in got[2]), got[2][:5]   # not the wall clock
    assert all(0 <= t < run_end_ns for t in times)


def test_the_run_clock_keeps_a_zero_stamp_and_logs_the_rest_at_the_runs_time():
    from slung_sim.liveview.run_clock import RunClock, is_clocked

    def cdr_stamped(sec: int, nanosec: int) -> bytes:
        return b'\x00\x01\x00\x00' + struct.pack('<iI', sec, nanosec) + bytes(8)

    clock = RunClock(lambda: 123)
    assert clock.log_time_ns(cdr_stamped(1797, 0), clocked=False) == 123   # before any
    assert clock.log_time_ns(cdr_stamped(0, 0), clocked=True) == 0          # the first state
    assert clock.log_time_ns(cdr_stamped(1797, 5), clocked=False) == 0      # a wall stamp
    assert clock.log_time_ns(cdr_stamped(2, 5), clocked=True) == 2_000_000_005
    assert clock.now_ns() == 2_000_000_005
    assert not is_clocked('diagnostic_msgs/msg/DiagnosticArray', stamped=True)
    assert is_clocked('slung_interfaces/msg/LoadState', stamped=True)
    assert not is_clocked('std_msgs/msg/String', stamped=False)
