"""The graph's topic names, in one place; imports no rclpy, so pure modules use it too.

``slung_sim.ros_common.qos`` re-exports them beside the QoS profiles.
"""

LOAD_STATE_TOPIC: str = '/slung/load_state'
WALL_FORCE_TOPIC: str = '/slung/wall_force'
TRACKED_ANGLE_TOPIC: str = '/slung/tracked_angle'
DIVERGENCE_TOPIC: str = '/slung/divergence'
#: The yaw monitor's verdicts (a monitor with watched_angle yaw); never mixed with the
#: swing verdicts on DIVERGENCE_TOPIC.
YAW_DIVERGENCE_TOPIC: str = '/slung/divergence/yaw'
#: The pitch monitor's verdicts (watched_angle pitch: the pitch about its trailing angle).
PITCH_DIVERGENCE_TOPIC: str = '/slung/divergence/pitch'
DRAG_TOPIC: str = '/slung/drag_estimate'
IMAGE_TOPIC: str = '/slung/camera/image'
DIAGNOSTICS_TOPIC: str = '/diagnostics'
CLOCK_TOPIC: str = '/clock'
#: The tunnel's freestream speed (FreestreamSpeed): the tunnel's own, not the load's, so
#: outside /slung.
FREESTREAM_SPEED_TOPIC: str = '/tunnel/freestream_speed'

#: Every monitor verdict topic (DivergenceStatus, transient local), in WATCHED_* order.
VERDICT_TOPICS: tuple[str, ...] = (DIVERGENCE_TOPIC, YAW_DIVERGENCE_TOPIC,
                                   PITCH_DIVERGENCE_TOPIC)

#: Thinned copies of the 1 kHz streams for the live view (every ``live_view_period_steps``-th
#: message, published only while someone listens): a viewer's reader on the full-rate
#: topic costs the control loop's publisher a delivery per step (measured: a LoadState
#: publish 41 -> 75 us), on its critical path. The live view serves them under the
#: full-rate names; the recorder never records them.
LIVE_PREFIX: str = '/slung/live'
LIVE_LOAD_STATE_TOPIC: str = LIVE_PREFIX + '/load_state'
LIVE_WALL_FORCE_TOPIC: str = LIVE_PREFIX + '/wall_force'
#: The full-rate topic each thinned one stands in for.
LIVE_SOURCES: dict[str, str] = {LOAD_STATE_TOPIC: LIVE_LOAD_STATE_TOPIC,
                                WALL_FORCE_TOPIC: LIVE_WALL_FORCE_TOPIC}


def is_live_copy(topic: str) -> bool:
    """True for a thinned live-view copy (``/slung/live/...``)."""
    return topic.startswith(LIVE_PREFIX + '/')
