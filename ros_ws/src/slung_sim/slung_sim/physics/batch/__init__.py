"""Many runs at once, compiled: the pendulum batch and the roll-yaw batch.

pendulum (simulate_batch) on pendulum_kernel; yaw (simulate_yaw_batch) on yaw_kernel,
yaw_vector and yaw_run; spatial (simulate_spatial_batch: roll, pitch and yaw) on
spatial_kernel (every wall model) and spatial_vector (SIMD, side walls only). numba is
imported only here.
"""
