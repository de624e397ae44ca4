# The state of the slung load at one instant, from any angle source: the simulator,
# the vision tracker, a gimbal encoder or a bag being played back. Every consumer
# (wall_aero, monitor, recorder, slung-compare) takes this one message, so sources
# are interchangeable in the graph.
#
# header.stamp: the instant the state describes (simulation time for the simulator,
#   the frame's capture time for vision, the sample time for an encoder).
# header.frame_id: the tunnel frame, origin at the sling pivot, x downstream,
#   y lateral toward the port (left-hand) wall, z up (REP 103).
#
# The swing (roll) angle theta is measured from the vertical, positive when the load
# swings toward +y, so that the load centre is at y = l sin(theta).
# Sentinel: NaN means "not measured" in any float field.

uint8 SOURCE_SIM=0
uint8 SOURCE_VISION=1
uint8 SOURCE_ENCODER=2
uint8 SOURCE_PLAYBACK=3

std_msgs/Header header

# Which kind of source produced this state (one of the SOURCE_* constants). A bag
# replayed by the player keeps the recorded source unless the player's
# mark_playback is set, which makes it SOURCE_PLAYBACK.
uint8 source
# Integration step (simulator) or video frame (vision) index [-].
uint64 step_index

# Swing (roll) angle about the pivot, about the x axis [rad].
float64 swing_angle_rad
# Swing (roll) rate [rad/s]; NaN when not measured.
float64 swing_rate_rad_s
# Yaw angle of the box about the sling (z) axis, 0 with the box's length along the
# stream, positive counter-clockwise seen from above [rad]; NaN when not measured
# (vision, the encoder). The simulator fills it: 0 with yaw locked.
float64 yaw_angle_rad
# Yaw rate [rad/s]; NaN when not measured, 0 from a simulator with yaw locked.
float64 yaw_rate_rad_s

# Position of the load centre relative to the pivot [m]; y is the lateral offset.
geometry_msgs/Point centre_position_m
# Velocity of the load centre [m/s]; NaN components when not measured.
geometry_msgs/Vector3 centre_velocity_m_s

# --- Added in contract version 2 (issue 21: pose from video), at the end --------------
uint8 CONTRACT_VERSION=2
# What yaw_angle_rad can say (yaw_ambiguity):
uint8 YAW_UNAMBIGUOUS=0
# the yaw itself (or NaN): the simulator, a marker pose.
uint8 YAW_MODULO_HALF_TURN=1
# known modulo pi, given in [-pi/2, pi/2): a camera above or below sees the planform,
# which looks the same turned half a turn (so does the box's airload: a rectangular box
# is symmetric under a half turn, and wall_aero accepts such a yaw).
uint8 YAW_MAGNITUDE_ONLY=2
# |yaw| folded into [0, pi/2], its sign unknown: the axial camera's apparent width.
# wall_aero refuses it with yaw_mode: free (the side force's sign follows the yaw's).

# The new fields' order keeps the message a whole number of 8-byte words on the wire
# (the integers first, the floats last), as version 1 was: a reader gets the bytes
# the writer made, with no end padding.
# The contract version its publisher wrote (CONTRACT_VERSION); 0 in a message the
# player converted from a version-1 bag.
uint8 contract_version
# What yaw_angle_rad means (one of the YAW_* constants above). 0 in a converted
# version-1 message, which is right: version 1 had a yaw only from the simulator.
uint8 yaw_ambiguity
# Pitch: the sling's fore-aft angle from the vertical, positive when the load trails
# downstream (+x); with pitch p the centre is at
# l (sin p, cos p sin theta, -cos p cos theta) [rad]. NaN when not measured; 0 from
# the planar simulator (pitch is not one of its degrees of freedom).
float64 pitch_angle_rad
# Pitch rate [rad/s]; NaN when not measured, 0 from the planar simulator.
float64 pitch_rate_rad_s
