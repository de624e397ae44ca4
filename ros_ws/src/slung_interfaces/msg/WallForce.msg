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

uint8 MODEL_NONE=0
uint8 MODEL_PAPER=1
uint8 MODEL_IMAGES=2
uint8 MODEL_IMAGES_TRUNCATED=3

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
# Part of lateral_force_n due to the positive (+W/2) wall's images [N].
float64 positive_wall_force_n
# Part of lateral_force_n due to the negative (-W/2) wall's images [N].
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
