"""The project's QoS profiles, chosen once, here.

Every topic of the graph is recorded or closes a control loop, so every profile is
RELIABLE: a lost LoadState or WallForce would stall a lockstep simulator, and a lost
sample would leave a hole in a recording or in the monitor's window. RELIABLE with
KEEP_LAST(10) was measured to lose 2.4% of messages at 1 kHz: under KEEP_LAST a
reliable writer never blocks, so a reader that falls behind by more than its depth
loses the oldest samples. The streaming depth is therefore ten seconds at 1 kHz, which
rides out a subscriber (monitor, recorder) stalling for seconds during a lockstep run
at 1-3 kHz, at a cost of a few MB per reader.
"""
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,
                       ReliabilityPolicy)

#: Depth of the streaming history: ten seconds of samples at 1 kHz.
STREAM_DEPTH: int = 10000

#: LoadState, WallForce, TrackedAngle: reliable, deep history, volatile.
STATE_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=STREAM_DEPTH,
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

#: Topic names of the graph, in one place.
LOAD_STATE_TOPIC: str = '/slung/load_state'
WALL_FORCE_TOPIC: str = '/slung/wall_force'
TRACKED_ANGLE_TOPIC: str = '/slung/tracked_angle'
DIVERGENCE_TOPIC: str = '/slung/divergence'
DRAG_TOPIC: str = '/slung/drag_estimate'
IMAGE_TOPIC: str = '/slung/camera/image'
DIAGNOSTICS_TOPIC: str = '/diagnostics'
CLOCK_TOPIC: str = '/clock'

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
