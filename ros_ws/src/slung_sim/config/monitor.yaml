# The divergence monitors on the simulator's (or any) LoadState stream: the swing
# monitor (/monitor) and, beside it, the yaw monitor (/yaw_monitor) and the pitch
# monitor (/pitch_monitor). Each node takes its own section, so one file starts all three.
# The thresholds are each watched angle's defaults (WatchedAngle.detector_defaults in
# slung_sim/monitor/watched_angle.py), written out so that a tunnel run can change them
# here; every one is also a runtime parameter.
# For the vision tracker: source_topic: '/slung/tracked_angle', source_type: 'TrackedAngle'
# (the swing monitor only: a camera does not measure yaw).
# Usage: ros2 run slung_sim monitor --ros-args --params-file <this file>
#        ros2 run slung_sim monitor --ros-args -r __node:=yaw_monitor --params-file <this file>
#        ros2 run slung_sim monitor --ros-args -r __node:=pitch_monitor --params-file <this file>
/monitor:
  ros__parameters:
    watched_angle: 'swing'
    source_topic: '/slung/load_state'
    source_type: 'auto'
    window_s: 20.0
    amplitude_threshold_rad: 0.7
    growth_rate_threshold_per_s: 0.004
    growth_rate_clear_per_s: 0.002
    min_cycles: 5.0
    min_amplitude_rad: 0.05
    # With a tunnel speed on /tunnel/freestream_speed: warn while the predicted margin at
    # the tunnel speed, 1 - U / U_divergence, is below this [-] (docs/nodes.md, "The
    # margin trend").
    margin_warning: 0.2
# The yaw of the box (LoadState's yaw_angle_rad, modulo half a turn), on
# /slung/divergence/yaw. The amplitude threshold is the turn toward broadside: 45 deg,
# past which the long side faces the stream more than the narrow side. The window is
# longer than the swing's: the paper's yaw oscillation runs at about half the roll
# frequency.
/yaw_monitor:
  ros__parameters:
    watched_angle: 'yaw'
    source_topic: '/slung/load_state'
    source_type: 'auto'
    no_yaw_notice_s: 2.0
    window_s: 40.0
    min_sample_interval_s: 0.01
    amplitude_threshold_rad: 0.7853981633974483
    growth_rate_threshold_per_s: 0.004
    growth_rate_clear_per_s: 0.002
    min_cycles: 5.0
    min_amplitude_rad: 0.05
# The pitch of the load (LoadState's pitch_angle_rad) about its running mean over the
# window, the trailing angle, on /slung/divergence/pitch (issue 22). The amplitude
# threshold, about the trailing angle, is 10 deg, a quarter of the swing's: the pitch the
# paper saw grows out of the swing's drag difference and is smaller. A simulator with
# pitch locked sends one pitch repeated (0), a camera or an encoder NaN: the monitor says
# so once after no_yaw_notice_s. Every monitor of a LoadState also reports the conical
# amplitude (conical_amplitude_rad) with the same thresholds.
/pitch_monitor:
  ros__parameters:
    watched_angle: 'pitch'
    source_topic: '/slung/load_state'
    source_type: 'auto'
    no_yaw_notice_s: 2.0
    window_s: 20.0
    amplitude_threshold_rad: 0.17453292519943295
    growth_rate_threshold_per_s: 0.004
    growth_rate_clear_per_s: 0.002
    min_cycles: 5.0
    min_amplitude_rad: 0.01
