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

# --- Added in contract version 2 (issue 21: pose from video), at the end --------------
uint8 CONTRACT_VERSION=2
# pose_status: how this frame's pose (yaw, pitch) came out.
uint8 POSE_NOT_MEASURED=0
# the tracker measures no pose (the swing-only detectors); yaw and pitch are NaN.
uint8 POSE_OK=1
# a pose passed every gate.
uint8 POSE_NO_MARKERS=2
# no marker of the layout was found (lost, occluded, out of view).
uint8 POSE_EDGE_ON=3
# the markers found are seen too obliquely for a pose.
uint8 POSE_REPROJECTION_ERROR=4
# the pose's reprojection error exceeded the gate.
uint8 POSE_INCONSISTENT=5
# the pose disagrees with the geometry (the load off its sling sphere, a jump).
uint8 POSE_YAW_AMBIGUOUS=6
# markerless yaw outside the band where the silhouette determines it; yaw is NaN.
uint8 POSE_NO_SILHOUETTE=7
# markerless: no usable silhouette of the load this frame.

# The integers first and the floats last: the message stays a whole number of 8-byte
# words on the wire, as version 1 was.
# The contract version its publisher wrote (CONTRACT_VERSION); 0 when converted by the
# player from a version-1 bag.
uint8 contract_version
# What yaw_angle_rad means: LoadState's YAW_* codes (0 unambiguous, 1 modulo a half
# turn, 2 magnitude only).
uint8 yaw_ambiguity
# One of the POSE_* codes above.
uint8 pose_status
# Number of markers the pose used [-]; 0 when none.
uint16 markers_used
# Yaw of the box about the sling axis in the tunnel frame, as LoadState's
# yaw_angle_rad [rad]; NaN when not measured this frame.
float64 yaw_angle_rad
# Pitch (fore-aft sling angle, positive trailing downstream) in the tunnel frame, as
# LoadState's pitch_angle_rad [rad]; NaN when not measured.
float64 pitch_angle_rad
# RMS reprojection error of the marker corners used for the pose [px]; NaN when the
# frame has no marker pose.
float64 reprojection_error_px
