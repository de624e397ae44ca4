# One video frame's measurement of the load, from the vision tracker.
#
# header.stamp: the frame's capture time (the video's own frame time, falling back to
#   frame_index / fps), plus the configured start time.
# header.frame_id: the camera's optical frame (x right, y down, z along the view).
#
# Sentinels: when the track is lost, swing_angle_rad and the centroid are NaN and
# confidence is 0. trailing_angle_rad is NaN when the camera cannot see it (a camera
# looking along the tunnel axis sees the swing, not the trailing angle).

std_msgs/Header header

# Index of the frame in the video, from 0 [-].
uint64 frame_index
# Swing angle atan2(dx, dy) of the centroid about the pivot pixel [rad]; NaN = lost.
float64 swing_angle_rad
# Sub-pixel centroid of the load in the image, column (u) and row (v) [px]; NaN = lost.
float64 centroid_u_px
float64 centroid_v_px
# Confidence of the detection, from 0 (lost) to 1 [-].
float32 confidence
# Trailing (drag) angle of the sling from the vertical, seen from the side [rad];
# NaN when not seen.
float64 trailing_angle_rad
