# The divergence monitor's verdict on one angle of one angle source, over a sliding
# window. A monitor watches one angle (watched_angle, one of the WATCHED_* constants):
# the swing (roll) angle on /slung/divergence, or the yaw of the box on
# /slung/divergence/yaw (a second monitor, watched_angle:=yaw); every angle, rate and
# amplitude below is of that watched angle.
#
# header.stamp: the time of the newest sample in the window (the source's time base,
#   so a replayed run is judged on bag time).
# header.frame_id: the source's frame, copied from its messages.
#
# Sentinels: NaN means "not estimated" (too few samples or cycles in the window);
# time_to_threshold_s is +inf when the amplitude is not growing.
#
# The margin trend (the last fields, added with issue 20): with a tunnel speed on
# /tunnel/freestream_speed the monitor identifies each speed's modes (after the step's
# settling) and fits the margin against speed (slung_sim.modal.live.LiveMargin). Without
# a tunnel speed, or before three speeds are identified, the prediction is NaN,
# speeds_identified 0 and the trend sequences empty.

uint8 STATE_INSUFFICIENT_DATA=0
uint8 STATE_STABLE=1
uint8 STATE_GROWING=2
uint8 STATE_DIVERGED=3

# Health of the loop that produced the samples, from the simulator's /diagnostics
# (its loop_health): UNKNOWN when no simulator reports one (a camera, an encoder, a
# bag), OK while the loop kept its limits, OVERRUN once a real-time loop broke
# max_force_age_steps or its least tick rate (or a lockstep loop held a stale force):
# a verdict marked OVERRUN came from physics that was not the model's.
# (Added with the real-time loop's health; older readers ignore it.)
uint8 LOOP_HEALTH_UNKNOWN=0
uint8 LOOP_HEALTH_OK=1
uint8 LOOP_HEALTH_OVERRUN=2

uint8 TRIGGER_NONE=0
uint8 TRIGGER_AMPLITUDE=1
uint8 TRIGGER_GROWTH_RATE=2
# The predicted margin at the tunnel speed (margin_at_tunnel_speed) is below
# margin_warning while the amplitude detector has no trigger of its own; the state stays
# the detector's. (Added with the margin trend.)
uint8 TRIGGER_MARGIN=3

# The angle the verdict is about. SWING: the source's swing_angle_rad (LoadState or
# TrackedAngle), as it is. YAW: LoadState's yaw_angle_rad, the box's yaw about the sling
# axis from the stream direction, reduced modulo pi into [-pi/2, pi/2) (the box looks
# the same turned by 180 deg), so |yaw| -> pi/2 is the turn from narrow side windward
# to broadside. A source that does not measure yaw (a camera, an encoder: NaN) gives
# only NaN samples, counted in nan_sample_count, and INSUFFICIENT_DATA.
# (Added with the yaw monitor, after loop_health; 0 = SWING is what every verdict
# before it was about.)
uint8 WATCHED_SWING=0
uint8 WATCHED_YAW=1
# PITCH: LoadState's pitch_angle_rad about its running mean over the window (the
# trailing angle, mean_angle_rad), so the amplitude is that of the pitch oscillation
# about the trailing equilibrium. (Added with contract version 2, issue 22.)
uint8 WATCHED_PITCH=2

std_msgs/Header header

# The verdict (one of the STATE_* constants).
uint8 state
# The trigger that set the state (one of the TRIGGER_* constants).
uint8 trigger

# Peak-envelope amplitude of the watched angle (watched_angle) at the newest sample [rad].
float64 amplitude_rad
# Exponential growth rate of the envelope; negative when decaying [1/s].
float64 growth_rate_per_s
# Growth of the envelope over one cycle, A(t + T) / A(t) [-].
float64 growth_factor_per_cycle
# Damping ratio from the logarithmic decrement; negative when growing [-].
float64 damping_ratio
# Dominant frequency of the watched angle [rad/s].
float64 frequency_rad_s
# Predicted time until the amplitude reaches amplitude_threshold_rad [s].
float64 time_to_threshold_s

# Thresholds in force.
# Hard amplitude threshold [rad].
float64 amplitude_threshold_rad
# Growth-rate threshold that sets GROWING [1/s].
float64 growth_rate_threshold_per_s
# Growth rate below which GROWING clears back to STABLE (hysteresis) [1/s].
float64 growth_rate_clear_per_s
# Cycles the window must hold before a growth verdict is given [-].
float64 min_cycles

# Topic the monitor is watching.
string source_topic
# Samples in the window [-].
uint32 window_sample_count
# NaN samples skipped since the monitor started [-].
uint64 nan_sample_count
# Health of the source's loop (one of the LOOP_HEALTH_* constants).
uint8 loop_health
# The angle this verdict is about (one of the WATCHED_* constants).
uint8 watched_angle

# -- the margin trend (issue 20; a verdict from an older bag has these not given)
# The tunnel speed in force at the newest sample (/tunnel/freestream_speed) [m/s];
# NaN = no tunnel speed known.
float64 tunnel_speed_m_s
# Predicted speed at which the margin vanishes (the lowest of the static divergence,
# damping and flutter-margin trends), from the speeds identified so far [m/s]; NaN = not
# predicted (fewer than three speeds, or no zero within reach of the fit).
float64 predicted_divergence_speed_m_s
# The prediction's 95 % band, low and high end [m/s]; high is +inf when the band does
# not rule out no divergence at all.
float64 predicted_divergence_speed_low_m_s
float64 predicted_divergence_speed_high_m_s
# 1 - tunnel_speed_m_s / predicted_divergence_speed_m_s: the fraction of the predicted
# speed still to go at the tunnel speed [-]; NaN = not predicted.
float64 margin_at_tunnel_speed
# The margin below which the monitor warns (trigger TRIGGER_MARGIN) [-].
float64 margin_warning
# Tunnel speeds whose dwell has been identified [-].
uint32 speeds_identified
# The trend's points, one per speed identified: the speed [m/s] and the quantity fitted
# there (the softening mode's natural frequency squared [rad^2/s^2] for a static
# divergence, the damping ratio [-] for a damping trend, the flutter margin [rad^4/s^4]
# for coupled modes): what the prediction extrapolates.
float64[] trend_speeds_m_s
float64[] trend_values

# -- contract version 2 (issue 22: pitch and the conical orbit; a verdict from an older
# bag has these not given: contract_version 0, conical_state 0, the floats NaN)
uint8 CONTRACT_VERSION=2
# CONTRACT_VERSION of the publisher [-]; 0 in a message converted from an older bag.
uint8 contract_version
# The conical amplitude's own verdict (one of the STATE_* constants, its trigger
# folded in: DIVERGED by amplitude, GROWING by growth rate, STABLE below the noise
# floor, a planar swing's 0 included); INSUFFICIENT_DATA from a source without a pitch
# (NaN: a camera, an encoder) and before min_cycles swing periods.
uint8 conical_state
# Running mean of the watched angle over the window [rad]: the pitch monitor's, the
# trailing angle its oscillation is judged about; NaN from a swing or yaw monitor (their
# angles are judged about 0) and when not estimated.
float64 mean_angle_rad
# Conical amplitude at the newest evaluation [rad]: the minor semi-axis of the orbit of
# (swing, pitch - its running mean) over the last two swing periods, sqrt(2 l_min) with
# l_min the smaller eigenvalue of the pair's covariance (for an elliptic orbit exactly
# its minor semi-axis; 0 for a planar swing). Every monitor that hears LoadState's
# swing and pitch fills it; NaN when either is not measured or not yet estimated.
float64 conical_amplitude_rad
# Exponential growth rate of conical_amplitude_rad over the window (log-linear fit of
# its evaluations) [1/s]; NaN when not estimated.
float64 conical_growth_rate_per_s
