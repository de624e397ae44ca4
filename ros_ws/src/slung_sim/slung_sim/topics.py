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
DRAG_TOPIC: str = '/slung/drag_estimate'
IMAGE_TOPIC: str = '/slung/camera/image'
DIAGNOSTICS_TOPIC: str = '/diagnostics'
CLOCK_TOPIC: str = '/clock'

#: Every monitor verdict topic (DivergenceStatus, transient local), by watched angle.
VERDICT_TOPICS: tuple[str, ...] = (DIVERGENCE_TOPIC, YAW_DIVERGENCE_TOPIC)
