# Preset: the 1/11-scale CONEX in the John J. Harper 7 x 9 ft tunnel.
# Same model, sling, flow and start as conex_42in.yaml; the test section is 9 ft = 2.7432 m
# wide and 7 ft = 2.1336 m high. box_rest_height_m: 0.0 = the box centre at mid-height at rest.
# The sling length is not in the paper: it is chosen so that the 42-inch preset's
# small-angle frequency sqrt(m g l / I_P) is the paper's simulated 4.51 rad/s (the paper
# measured 3.7 rad/s on video in the 42-inch tunnel). Floats keep a decimal point so ROS 2
# types them as doubles. inertia_about_pivot_kg_m2: 0.0 = from the box geometry;
# equivalent_radius_m: 0.0 = sqrt(L w / pi); forcing_frequency_rad_s: 0.0 = the free swing's,
# by FFT. forcing_gain_s is the Case 4 gain matched on the 42-inch preset with the paper
# walls (the Case 3 amplitude, 0.02 N, as the peak yaw force over the first swing), kept
# the same in every tunnel. Physics: slung_sim/physics/*.py docstrings and docs/physics.md.
# Usage: ros2 run slung_sim simulator --ros-args --params-file <this file>
/**:
  ros__parameters:
    box_length_m: 0.22167272727272727
    box_width_m: 0.16625454545454546
    box_height_m: 0.16625454545454546
    mass_kg: 1.4831209573553719
    sling_length_m: 0.38925433671391385
    inertia_about_pivot_kg_m2: 0.0
    damping_n_m_s_per_rad: 0.0
    gravity_m_s2: 9.80665
    tunnel_width_m: 2.7432
    tunnel_height_m: 2.1336
    box_rest_height_m: 0.0
    freestream_speed_m_s: 6.7056
    air_density_kg_m3: 1.225
    equivalent_radius_m: 0.0
    forcing_amplitude_n: 0.02
    forcing_frequency_rad_s: 0.0
    forcing_phase_rad: 1.5707963267948966
    forcing_gain_s: 0.0506888263
    initial_angle_rad: 0.5235987755982988
    initial_rate_rad_s: 0.0
    dt_s: 0.001
    duration_s: 50.0
    wall_model: 'paper'
    forcing: 'none'
