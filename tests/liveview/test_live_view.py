"""The live_view node as a process, with a real Foxglove WebSocket client.

The client (``websockets``, subprotocol ``foxglove.sdk.v1``) reads the advertisement
of the graph's channels with their schemas, subscribes, and decodes the binary
message frames with rosbags' CDR deserializer (the project's typestore); a stalled
client (one that never reads) and a disconnected one cost the lockstep loop nothing.
"""
from __future__ import annotations

import asyncio
import re
import signal
import statistics
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # --import-mode=importlib: the helpers beside this file
from foxglove_client import (  # noqa: E402
    is_message_data,
    open_client,
    parse_message_data,
    subscribe,
    wait_for_channels,
)
from message_samples import message_differences, sample_message  # noqa: E402
from ros2_run import ExecutableNotFound, find_executable  # noqa: E402


def _workspace_sourced() -> bool:
    try:
        find_executable('slung_sim', 'live_view')
    except (ExecutableNotFound, OSError, LookupError):  # not sourced, or not built
        return False
    return True


if not _workspace_sourced():
    pytest.skip('needs the built workspace: source env.sh', allow_module_level=True)
pytestmark = pytest.mark.ros
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from slung_interfaces.msg import DivergenceStatus, LoadState  # noqa: E402
from slung_sim.bag.typestore import project_typestore  # noqa: E402
from slung_sim.liveview.schemas import ros2msg_schema  # noqa: E402
from slung_sim.physics.cases import case_config  # noqa: E402
from slung_sim.physics.pendulum.integrate import simulate  # noqa: E402
from slung_sim.physics.presets import format_parameter_file, load_preset  # noqa: E402
from slung_sim.ros_common import qos  # noqa: E402
from slung_sim.ros_common.conversions import diagnostic_values  # noqa: E402

LOAD_STATE_TYPE = 'slung_interfaces/msg/LoadState'
DIVERGENCE_TYPE = 'slung_interfaces/msg/DivergenceStatus'


def start_live_view(ros_graph, **parameters):
    """Start live_view on a free port; return the process and the port it serves."""
    process = ros_graph.start('slung_sim', 'live_view',
                              parameters={'port': 0, 'discovery_period_s': 0.1,
                                          **parameters})
    match = process.wait_for_output(r'serving .* on ws://127\.0\.0\.1:(\d+) ', timeout_s=30)
    return process, int(match.group(1))


def load_state_sample(step_index: int) -> LoadState:
    """A LoadState with every field set (NaN, inf, non-ASCII frame), told apart by its
    step index and stamp."""
    message = sample_message(LoadState, f'live-{step_index}')
    message.step_index = step_index
    message.header.stamp.sec, message.header.stamp.nanosec = 100 + step_index, 250_000
    return message


def spin_probe(probe) -> None:
    probe.executor.spin_once(timeout_sec=0.0)


@pytest.mark.both_executors
def test_client_gets_the_channels_and_decodes_what_was_published(ros_graph) -> None:
    probe = ros_graph.probe
    states = probe.node.create_publisher(LoadState, qos.LOAD_STATE_TOPIC, qos.STATE_QOS)
    statuses = probe.node.create_publisher(DivergenceStatus, qos.DIVERGENCE_TOPIC,
                                           qos.STATUS_QOS)
    # Published before any viewer: the latched verdict reaches a viewer joining late.
    verdict = sample_message(DivergenceStatus, 'live-verdict')
    verdict.header.stamp.sec, verdict.header.stamp.nanosec = 42, 5
    statuses.publish(verdict)
    live_view, port = start_live_view(ros_graph)
    store = project_typestore()
    sent: dict[int, LoadState] = {}

    async def session() -> tuple[dict, list]:
        ws = await open_client(port)
        try:
            channels = await wait_for_channels(
                ws, {qos.LOAD_STATE_TOPIC, qos.DIVERGENCE_TOPIC})
            await subscribe(ws, {1: channels[qos.LOAD_STATE_TOPIC]['id'],
                                 2: channels[qos.DIVERGENCE_TOPIC]['id']})
            frames: list = []
            deadline = time.monotonic() + 30.0
            step = 0
            while time.monotonic() < deadline:
                # Publish on, until the bridge (subscribing now) has forwarded enough.
                sent[step] = load_state_sample(step)
                states.publish(sent[step])
                step += 1
                spin_probe(probe)
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.01)
                except TimeoutError:
                    continue
                if is_message_data(frame):
                    frames.append(parse_message_data(frame))
                ids = {f.subscription_id for f in frames}
                if sum(f.subscription_id == 1 for f in frames) >= 50 and 2 in ids:
                    break
            return channels, frames
        finally:
            await ws.close()

    channels, frames = asyncio.run(session())
    for topic, msgtype in ((qos.LOAD_STATE_TOPIC, LOAD_STATE_TYPE),
                           (qos.DIVERGENCE_TOPIC, DIVERGENCE_TYPE)):
        channel = channels[topic]
        assert channel['encoding'] == 'cdr'
        assert channel['schemaEncoding'] == 'ros2msg'
        assert channel['schemaName'] == msgtype
        assert channel['schema'] == ros2msg_schema(msgtype).text
    decoded_states = [f for f in frames if f.subscription_id == 1]
    decoded_verdicts = [f for f in frames if f.subscription_id == 2]
    assert len(decoded_states) >= 50 and decoded_verdicts, live_view.output()
    for frame in decoded_states:
        message = store.deserialize_cdr(frame.payload, LOAD_STATE_TYPE)
        expected = sent[message.step_index]
        assert message_differences(expected, message) == []
        assert frame.log_time_ns == (expected.header.stamp.sec * 10**9
                                     + expected.header.stamp.nanosec)
    # Forwarded in order, none twice.
    indices = [store.deserialize_cdr(f.payload, LOAD_STATE_TYPE).step_index
               for f in decoded_states]
    assert indices == sorted(set(indices))
    latched = store.deserialize_cdr(decoded_verdicts[0].payload, DIVERGENCE_TYPE)
    assert message_differences(verdict, latched) == []
    assert decoded_verdicts[0].log_time_ns == 42 * 10**9 + 5
    assert 'Traceback' not in live_view.output()


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_stops_by_signal_with_a_client_connected_and_leaves_nothing(ros_graph, sig) -> None:
    probe = ros_graph.probe
    states = probe.node.create_publisher(LoadState, qos.LOAD_STATE_TOPIC, qos.STATE_QOS)
    states.publish(load_state_sample(0))
    live_view, port = start_live_view(ros_graph)

    async def connect_and_subscribe():
        ws = await open_client(port)
        channels = await wait_for_channels(ws, {qos.LOAD_STATE_TOPIC})
        await subscribe(ws, {1: channels[qos.LOAD_STATE_TOPIC]['id']})
        return ws

    loop = asyncio.new_event_loop()
    try:
        ws = loop.run_until_complete(connect_and_subscribe())
        probe.spin_until(lambda: 'a viewer subscribed to /slung/load_state'
                         in live_view.output(), 20, 'the bridge to subscribe')
        for step in range(200):
            states.publish(load_state_sample(step))
        assert live_view.stop(sig, timeout_s=15) == 0, live_view.output()
        # The viewer sees the server go: after what was queued, the connection closes.
        loop.run_until_complete(asyncio.wait_for(read_until_closed(ws), 10))
    finally:
        loop.close()
    output = live_view.output()
    assert 'Traceback' not in output and 'stopped serving' in output, output
    with pytest.raises(ProcessLookupError):
        import os
        os.kill(live_view.pid, 0)


async def read_until_closed(ws) -> int:
    """Read frames until the server closes the connection; return how many came."""
    from websockets.exceptions import ConnectionClosed
    count = 0
    try:
        while True:
            await ws.recv()
            count += 1
    except ConnectionClosed:
        return count


def test_playback_through_the_player_looks_as_live_under_sim_time(ros_graph,
                                                                  tmp_path: Path) -> None:
    """A bag played back (looping) reaches the viewer as the recorded bytes, with the
    recorded stamps as log times, while the bridge runs on the player's /clock."""
    sys.path.insert(0, str(HERE.parent / 'bag'))
    from bag_samples import write_stream
    recorded = write_stream(tmp_path / 'bag', 200, step_ns=10_000_000)
    stamps = {data: project_typestore().deserialize_cdr(data, LOAD_STATE_TYPE).header.stamp
              for data in recorded}
    live_view, port = start_live_view(ros_graph, use_sim_time=True)
    ros_graph.start('slung_sim', 'player', parameters={'bag': str(tmp_path / 'bag'),
                                                        'loop': True})

    async def watch() -> list:
        ws = await open_client(port)
        try:
            channels = await wait_for_channels(ws, {qos.LOAD_STATE_TOPIC}, timeout_s=60)
            await subscribe(ws, {3: channels[qos.LOAD_STATE_TOPIC]['id']})
            frames = []
            while len(frames) < 100:
                frame = await asyncio.wait_for(ws.recv(), 60)
                if is_message_data(frame):
                    frames.append(parse_message_data(frame))
            return frames
        finally:
            await ws.close()

    frames = asyncio.run(watch())
    for frame in frames:
        assert frame.payload in stamps, 'forwarded bytes differ from the recorded ones'
        stamp = stamps[frame.payload]
        assert frame.log_time_ns == stamp.sec * 10**9 + stamp.nanosec
    assert 'Traceback' not in live_view.output()


def test_a_port_in_use_is_one_line_and_exit_status_2(ros_graph) -> None:
    _, port = start_live_view(ros_graph)
    second = ros_graph.start('slung_sim', 'live_view', parameters={'port': port},
                             name='live_view_2')
    assert second.wait_for_exit(30) == 2
    assert re.search(rf'\[ERROR\] live_view: cannot serve on ws://127\.0\.0\.1:{port}: .*in use',
                     second.output()), second.output()
    assert 'Traceback' not in second.output()
    bad = ros_graph.start('slung_sim', 'live_view', parameters={'topics': 'slung/*'},
                          name='live_view_bad')
    assert bad.wait_for_exit(30) == 2
    assert "'slung/*' is not an absolute topic name" in bad.output(), bad.output()


# -- the loop it watches -------------------------------------------------------------
#: Runs with a stalled viewer, and as many without, in the order without, with, with,
#: without, ... so that a drift in the machine's load cancels.
VIEWED_RUNS = 4

_RUN_LINE = re.compile(r'\[(\d+\.\d+)\] \[simulator\]: run_state (running|finished) at step')


def run_wall_times(output: str) -> list[float]:
    """Wall time of each finished run, from the simulator's own log stamps [s]."""
    times, started = [], None
    for stamp, state in _RUN_LINE.findall(output):
        if state == 'running':
            started = float(stamp)
        elif started is not None:
            times.append(float(stamp) - started)
            started = None
    return times


def test_a_stalled_or_disconnected_viewer_neither_blocks_nor_changes_the_lockstep_loop(
        ros_graph, tmp_path: Path) -> None:
    """Runs of the same lockstep case, alternately with a viewer that subscribed to the
    state and the verdict and then never reads, and with none (the viewer having gone
    without a word): every run finishes (a bridge that waited on its stalled client's
    socket would hold the loop once the socket's buffers filled, a few hundred states
    in) and equals the offline computation. The wall times are printed, not asserted:
    the 5 % target is a speed target, and a timed test on a shared 2-core machine swung
    by -14 % to +34 % between runs of the same code (docs/nodes.md, live_view). The
    figure is measured by bench/bench_liveview.py (docs/benchmarks.md, bench_liveview)."""
    base = load_preset('conex_42in').replace(duration_s=3.0)
    config = case_config(4, base, gain_s=base.forcing_gain_s)
    params = tmp_path / 'case4.yaml'
    params.write_text(format_parameter_file(config.to_parameters()))
    offline = simulate(config)
    probe = ros_graph.probe
    diagnostics = probe.subscribe(qos.DIAGNOSTICS_TOPIC, DiagnosticArray, qos.STATUS_QOS)

    def simulator_states(run_state: str) -> list[dict[str, str]]:
        return [values for array in diagnostics for s in array.status
                if s.name.startswith('simulator')
                for values in [diagnostic_values(s)] if values.get('run_state') == run_state]

    ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    ros_graph.start('slung_sim', 'monitor')
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'autostart': False})
    live_view, port = start_live_view(ros_graph)
    probe.spin_until(lambda: simulator_states('ready'), 60, 'the simulator to be ready')

    def state_readers() -> int:
        """Readers matched by the simulator's LoadState writer, from its newest status."""
        statuses = [diagnostic_values(s) for array in diagnostics for s in array.status
                    if s.name.startswith('simulator')]
        return int(statuses[-1]['load_state_subscribers'])

    # wall_aero and the monitor.
    probe.spin_until(lambda: state_readers() == 2, 60, 'wall_aero and the monitor to match')
    listeners = state_readers()

    def one_run(first: bool) -> None:
        done = len(run_wall_times(simulator.output()))
        if first:
            response = probe.call_service(SetBool, '/simulator/pause',
                                          SetBool.Request(data=False))
        else:
            response = probe.call_service(Trigger, '/simulator/reset', Trigger.Request())
        assert response.success, response.message
        probe.spin_until(lambda: len(run_wall_times(simulator.output())) > done, 120,
                         'the run to finish')

    loop = asyncio.new_event_loop()

    async def stalled_viewer():
        ws = await open_client(port)
        channels = await wait_for_channels(ws, {qos.LOAD_STATE_TOPIC, qos.DIVERGENCE_TOPIC})
        await subscribe(ws, {1: channels[qos.LOAD_STATE_TOPIC]['id'],
                             2: channels[qos.DIVERGENCE_TOPIC]['id']})
        # From here on the client never reads: its socket's buffers fill, then TCP stops
        # the server's sends to it.
        ws.transport.pause_reading()
        return ws

    subscribed = 'a viewer subscribed to /slung/load_state'
    left = 'no viewer on /slung/load_state any more'
    viewed_runs: list[int] = []

    def split_times() -> tuple[list[float], list[float]]:
        times = run_wall_times(simulator.output())
        return ([t for k, t in enumerate(times) if k not in viewed_runs and k > 0],
                [times[k] for k in viewed_runs])

    try:
        one_run(first=True)   # the warm-up run
        run = 1
        for pair in range(VIEWED_RUNS):
            for viewed in ((False, True) if pair % 2 == 0 else (True, False)):
                if not viewed:
                    one_run(first=False)
                    run += 1
                    continue
                ws = loop.run_until_complete(stalled_viewer())
                probe.spin_until(lambda pair=pair: live_view.output().count(subscribed) > pair, 20,
                                 'the bridge to subscribe for the viewer')
                # The bridge reads the simulator's thinned copy, never the 1 kHz stream
                # (matched before the run: no discovery traffic during it).
                assert 'served from its thinned copy /slung/live/load_state' in \
                    live_view.output()
                probe.spin_until(
                    lambda: probe.node.count_subscribers(qos.LIVE_LOAD_STATE_TOPIC) == 1, 30,
                    'the bridge to read the thinned copy')
                assert state_readers() == listeners
                one_run(first=False)
                viewed_runs.append(run)
                run += 1
                ws.transport.abort()   # the viewer goes away without a word
                loop.run_until_complete(asyncio.sleep(0.1))   # (the loop closes the socket)
                probe.spin_until(lambda pair=pair: live_view.output().count(left) > pair, 20,
                                 'the bridge to leave the topic')
                probe.spin_until(
                    lambda: probe.node.count_subscribers(qos.LIVE_LOAD_STATE_TOPIC) == 0, 30,
                    'the bridge to leave the thinned copy')
    finally:
        loop.close()

    baseline, viewed_times = split_times()
    report = (f'lockstep run wall times [s]: without a viewer {baseline} (median '
              f'{statistics.median(baseline):.3f}), with a stalled viewer {viewed_times} '
              f'(median {statistics.median(viewed_times):.3f})')
    print(report)
    # The result is the offline computation's, with and without the viewer (the
    # simulator reports its final state while finished, after every run).
    finals = simulator_states('finished')
    assert finals
    for values in finals:
        assert int(values['step_index']) == config.step_count, values
        # Exact: the diagnostics carry the float's repr, and lockstep is bit for bit.
        assert float(values['swing_angle_rad']) == float(offline.swing_angle_rad[-1]), values
    # The viewer was really served (the bridge forwarded states, the SDK dropped them).
    assert live_view.stop() == 0
    forwarded = re.search(r"'/slung/load_state': (\d+)", live_view.output())
    assert forwarded and int(forwarded.group(1)) > 0, live_view.output()
    assert len(viewed_times) == VIEWED_RUNS and len(baseline) == VIEWED_RUNS, report


# -- the main job --------------------------------------------------------------------
def test_main_job_with_live_serves_the_run_it_prints_the_address_of(ros_graph,
                                                                     tmp_path: Path) -> None:
    job = ros_graph.start('slung_sim', 'slung-closed-loop', '--duration-s', '8', '--live', '0',
                          '--wait-for-viewer', '--out-dir', str(tmp_path))
    match = job.wait_for_output(r'live view: connect Foxglove to ws://127\.0\.0\.1:(\d+) '
                                r'.*import the layout (\S+)', timeout_s=120)
    port, layout = int(match.group(1)), Path(match.group(2))
    assert layout.is_file() and layout.name == 'slung_live_view.json'
    store = project_typestore()

    async def watch() -> list[int]:
        ws = await open_client(port)
        try:
            channels = await wait_for_channels(ws, {qos.LOAD_STATE_TOPIC}, timeout_s=120)
            await subscribe(ws, {7: channels[qos.LOAD_STATE_TOPIC]['id']})
            steps: list[int] = []
            while len(steps) < 100:
                frame = await asyncio.wait_for(ws.recv(), 60)
                if is_message_data(frame):
                    data = parse_message_data(frame)
                    assert data.subscription_id == 7
                    steps.append(store.deserialize_cdr(data.payload,
                                                       LOAD_STATE_TYPE).step_index)
            return steps
        finally:
            await ws.close()

    steps = asyncio.run(watch())
    assert steps == sorted(steps) and len(set(steps)) == len(steps)
    # The run waited for the viewer, until the simulator had matched the live view's
    # reader of the thinned copy (issue 25, item 21): it sees the run from step 0.
    assert steps[0] == 0, steps[:5]
    assert job.wait_for_exit(240) == 0, job.output()
    output = job.output()
    assert 'waiting for a viewer to subscribe before the run starts' in output
    # With a viewer connected the recorder still got every state (the bridge's reader
    # is not counted as one of the graph's listeners).
    bag = Path(re.search(r'bag:\s+(\S+)', output).group(1))
    from slung_sim.bag.reader import BagReader
    with BagReader(bag) as reader:
        states = reader.read_topic_arrays(qos.LOAD_STATE_TOPIC)['step_index']
        # The thinned copies are never recorded.
        assert not [topic for topic in reader.topics if topic.startswith('/slung/live/')]
    assert list(states) == list(range(8001)), (states[:3], states.size)
    assert 'started live_view' in output and 'did not exit cleanly' not in output, output
    assert 'Traceback' not in output
