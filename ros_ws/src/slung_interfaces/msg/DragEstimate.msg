# Drag coefficient estimated from the steady trailing angle of the sling, as the paper
# did: C_D = m g tan(phi) / (q S_ref).
#
# header.stamp: the end of the averaging window the estimate covers.
# header.frame_id: the camera's optical frame the trailing angle was measured in.
# Sentinel: NaN when no valid trailing angle was seen in the window.

std_msgs/Header header

# Mean trailing angle phi over the window [rad].
float64 trailing_angle_rad
# Standard deviation of the trailing angle over the window [rad].
float64 trailing_angle_std_rad
# Dynamic pressure q = rho U^2 / 2 used [Pa].
float64 dynamic_pressure_pa
# Reference area S_ref used [m^2].
float64 reference_area_m2
# Load mass used [kg].
float64 mass_kg
# Drag coefficient [-].
float64 drag_coefficient
# Number of valid frames averaged [-].
uint32 sample_count
