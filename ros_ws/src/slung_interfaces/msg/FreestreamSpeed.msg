# The wind tunnel's freestream speed, on /tunnel/freestream_speed: the speed of the
# undisturbed stream upstream of the model, set by the tunnel (or, in simulation, by
# slung-closed-loop --speed-schedule). Published when the speed changes, or ahead of
# time for a schedule; reliable and transient local with depth 100, so a node that
# joins late gets the speeds so far.
#
# header.stamp: when this speed takes (or took) effect, on the graph clock (the states'
#   time base: sim time for the simulator, the source's time for a recorded or measured
#   run). A stamp ahead of the graph's time is a speed scheduled in advance. A node that
#   follows the speed applies it from its first step at or after the stamp (never
#   inside one), or on arrival when it comes after its stamp.
# header.frame_id: 'tunnel' (the tunnel frame, x downstream).
#
# Sentinels: speed_m_s NaN means "unknown" (the tunnel's speed is not known, e.g. its
# sensor failed); a follower refuses it, and a non-positive or infinite speed, and
# keeps the speed it had.

std_msgs/Header header

# Freestream speed, along +x [m/s]; NaN = unknown.
float64 speed_m_s
