# What the tunnel walls do to the load at one LoadState, computed by wall_aero from
# a 2-D doublet model of the box and its mirror images behind the walls.
#
# header.stamp: copied from the LoadState it answers, so that a lockstep simulator can
#   match the force to the step it was computed for.
# header.frame_id: the tunnel frame of that LoadState (REP 103: x downstream,
#   y toward the port wall, z up; origin at the pivot).
#
# The walls are at y = +W/2 (port, "positive wall") and y = -W/2 (starboard,
# "negative wall") about the pivot's line.
#
# Contract version 2 (yaw as a degree of freedom) added contract_version,
# yaw_moment_n_m and airload_side_force_n at the end; version 1 had neither. Contract
# version 3 (pitch as a degree of freedom, issue 22) added vertical_force_n,
# drag_force_n and pitch_moment_n_m after them. Bags keep the definition they were
# written with; docs/interfaces.md says how each version is read and played back.
#
# With yaw locked (wall_aero's yaw_mode locked, the default) the force is the chosen
# wall model's at the swing angle, and the yaw fields are NaN. With yaw free the force
# is the yawed section's exact image series (plus an airload map's side force) at the
# state's swing angle, swing rate, yaw angle and yaw rate; positive_wall_force_n and
# negative_wall_force_n are then NaN (the yawed series is summed whole).

# The version of this contract the publisher wrote (contract_version carries it).
uint8 CONTRACT_VERSION=3

uint8 MODEL_NONE=0
uint8 MODEL_PAPER=1
uint8 MODEL_IMAGES=2
uint8 MODEL_IMAGES_TRUNCATED=3
# The box's own section between the walls (boundary integral, tabulated), no fields added:
# the per-wall parts are NaN and image_positions_m is empty (docs/interfaces.md).
uint8 MODEL_SECTION=4
# The 3-D box in the closed section (side walls, floor and ceiling; walls/closed), no
# fields added: the per-wall parts are NaN and image_positions_m is empty.
uint8 MODEL_CLOSED=5

std_msgs/Header header

# step_index of the LoadState this force answers [-].
uint64 step_index
# The wall model used (one of the MODEL_* constants).
uint8 model
# The model's name as given to wall_aero: "none", "paper", "images" or "images-N".
string model_name
# Number of images summed; 0 for the closed-form (infinite) series [-].
uint32 image_count

# Lateral force on the load along +y [N].
float64 lateral_force_n
# Moment about the pivot, about +x (positive drives theta up) [N m].
float64 pivot_moment_n_m
# Part of lateral_force_n due to the positive (+W/2) wall's images [N]; NaN with yaw free.
float64 positive_wall_force_n
# Part of lateral_force_n due to the negative (-W/2) wall's images [N]; NaN with yaw free.
float64 negative_wall_force_n

# Lateral (y) positions of the images used [m]; for the closed form, the nearest
# image behind each wall (negative-wall image first).
float64[] image_positions_m

# Solid-blockage velocity ratio at the body, (U_local - U) / U [-]; NaN when the
# model does not define it.
float64 blockage_velocity_ratio
# Local lateral stiffness dF/dy at this offset [N/m]. Positive near the centre: the
# walls pull the load toward the nearer wall, a negative spring (restoring constant
# -dF/dy < 0) that lowers the swing frequency slightly.
float64 stiffness_n_per_m

# -- contract version 2 --------------------------------------------------------------
# CONTRACT_VERSION of the publisher [-]; a version-1 message has no such field.
uint8 contract_version
# Yaw moment on the box about the sling (z) axis, positive increasing the yaw angle
# (LoadState.yaw_angle_rad) [N m]; NaN when wall_aero runs with yaw locked.
float64 yaw_moment_n_m
# Part of lateral_force_n from the quasi-steady airload map (separated flow), along +y
# [N]; 0 with potential flow alone, NaN with yaw locked.
float64 airload_side_force_n

# -- contract version 3 --------------------------------------------------------------
# Pitch as a degree of freedom (wall_aero's pitch_mode free): the loads the pitch
# equation needs, at the state's swing, pitch and yaw angles and rates
# (physics.spatial.spatial_wall_loads). With pitch_mode locked (the default) all three
# are NaN; a version-1 or version-2 message played from a bag has them NaN too.
# Vertical force on the box at its centre, along +z (up) [N]; 0 from a model with side
# walls only (the 2-D strip has no floor or ceiling).
float64 vertical_force_n
# Drag on the box along +x (downstream) [N]: the stream's drag on the projected area at
# the state's yaw (the preset's drag_coefficient, or an airload map's C_D(yaw)).
float64 drag_force_n
# Generalized force on the pitch angle (LoadState.pitch_angle_rad) from all of
# wall_aero's loads (the walls' forces, the drag and the side force), positive driving
# the pitch up (the load trailing further downstream) [N m].
float64 pitch_moment_n_m
