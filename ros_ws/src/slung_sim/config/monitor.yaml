# The divergence monitor on the simulator's (or any) LoadState stream.
# The thresholds are DetectorConfig's defaults (slung_sim/monitor/divergence.py), written
# out so that a tunnel run can change them here; every one is also a runtime parameter.
# For the vision tracker: source_topic: '/slung/tracked_angle', source_type: 'TrackedAngle'.
# Usage: ros2 run slung_sim monitor --ros-args --params-file <this file>
/monitor:
  ros__parameters:
    source_topic: '/slung/load_state'
    source_type: 'auto'
    window_s: 20.0
    amplitude_threshold_rad: 0.7
    growth_rate_threshold_per_s: 0.004
    growth_rate_clear_per_s: 0.002
    min_cycles: 5.0
    min_amplitude_rad: 0.05
