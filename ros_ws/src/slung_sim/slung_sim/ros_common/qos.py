"""The project's QoS profiles, chosen once, here, each with the measured reason.

Two kinds of reader, two kinds of profile:

- **Logging** readers (recorder, monitor, tests, dashboards) must see every sample:
  :data:`STREAM_QOS` is RELIABLE with ten seconds of history at 1 kHz. RELIABLE with
  KEEP_LAST(10) was measured to lose 2.4% of messages at 1 kHz: under KEEP_LAST a
  reliable writer never blocks, so a reader that falls behind by more than its depth
  loses the oldest samples. Every publisher of a stream uses it too, so a reliable
  reader that needs a resend finds it in the writer's history.
- **Control-loop** readers (wall_aero's LoadState, the simulator's WallForce) must act
  on the state the load is in *now*: :data:`CONTROL_QOS` is RELIABLE KEEP_LAST(1), so a
  backlog is dropped by DDS, never worked through. With the 10 000-deep stream
  history on these two subscriptions, a CPU-starved wall_aero answered states 17 s
  old (force age mean 16 918 steps in a 30 s real-time run at 1 kHz). Lockstep has a
  single state in flight (the next one is only sent when its force is back), so the
  newest sample is the only one and the run stays bit for bit equal to ``simulate``;
  in real time the readers drop what they did not get to and count the gaps in
  ``step_index``. wall_aero needs no mode switch: it always answers the newest state.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# The graph's topic names live in slung_sim.topics (no rclpy), re-exported here.
from slung_sim.topics import (  # noqa: F401  (re-exported)
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    DIVERGENCE_TOPIC,
    DRAG_TOPIC,
    FREESTREAM_SPEED_TOPIC,
    IMAGE_TOPIC,
    LIVE_LOAD_STATE_TOPIC,
    LIVE_WALL_FORCE_TOPIC,
    LOAD_STATE_TOPIC,
    TRACKED_ANGLE_TOPIC,
    VERDICT_TOPICS,
    WALL_FORCE_TOPIC,
    YAW_DIVERGENCE_TOPIC,
)

#: Depth of the streaming history: ten seconds of samples at 1 kHz.
STREAM_DEPTH: int = 10000

#: LoadState, WallForce, TrackedAngle publishers and their logging readers: reliable,
#: deep history, volatile.
STREAM_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=STREAM_DEPTH,
    durability=DurabilityPolicy.VOLATILE,
)

#: The former name of :data:`STREAM_QOS`, kept for the other packages' readers.
STATE_QOS = STREAM_QOS

#: The control loop's readers (wall_aero on LoadState, the simulator on WallForce):
#: reliable, the newest sample only, volatile. Compatible with STREAM_QOS writers.
CONTROL_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    durability=DurabilityPolicy.VOLATILE,
)

#: DivergenceStatus and DragEstimate: reliable and transient-local, so that a
#: late-joining subscriber (a dashboard, a test) still gets the latest verdict.
STATUS_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: FreestreamSpeed: reliable, transient local, depth 100 (``modal.live.MAX_SCHEDULE_SPEEDS``).
#: The speed changes seldom; a stepped run publishes its whole schedule before it starts,
#: each speed stamped with when it takes effect, so every follower switches at the same
#: step in every run. The depth keeps the whole schedule for the writer's matched readers
#: (a reliable KEEP_LAST(1) writer drops a speed not yet acknowledged when the next is
#: written) and gives a node that joins late (a monitor restarted, a recorder, a viewer)
#: the speeds of the run so far at once.
TUNNEL_SPEED_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: Annotated camera images (sensor_msgs/Image): reliable and volatile like the state, but
#: images are large, so a slow viewer holds 10 frames, not a thousand.
IMAGE_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    durability=DurabilityPolicy.VOLATILE,
)

#: /clock: reliable and shallow; only the newest time matters to a listener.
CLOCK_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    durability=DurabilityPolicy.VOLATILE,
)

#: The live view's (a viewer's) subscription to a stream: best effort, so that the
#: graph's writers never wait for, acknowledge or resend to it, and shallow, so that a
#: starved bridge skips to the newest samples instead of working through a backlog.
VIEWER_STREAM_QOS = QoSProfile(
    reliability=ReliabilityPolicy.BEST_EFFORT,
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    durability=DurabilityPolicy.VOLATILE,
)

#: The live view's subscription to a latched status (every publisher transient local):
#: reliable and transient local, so that a viewer joining late gets the latest verdict.
VIEWER_STATUS_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
