"""Pure physics of the slung load: pendulum, walls, forcing, integration, analysis, presets.

Nothing here imports rclpy. The simulator and wall_aero nodes and the offline tools
call the same functions.

Modules
-------
load
    Box geometry, moment of inertia, the compound-pendulum equation, the sling length
    for a given frequency, the exact large-amplitude period.
walls
    ``make_wall_model(name, config)`` for ``none``, ``paper``, ``images``, ``images-N``,
    ``section``;
    ``WallModel.evaluate(swing_angle_rad) -> WallForceResult`` (WallForce.msg's fields).
wall_force_laws
    The models' force laws as plain arithmetic, shared with the batch kernel.
forcing
    The yaw stand-ins (``sine``, ``wall_derivative``); a leaf.
integrate
    ``PendulumStepper`` (the node's stepper), ``simulate``, ``simulate_batch``, and
    ``resolve_forcing`` (the free-swing frequency a sine at frequency 0 needs).
batch_kernel
    The compiled (numba) loop under ``simulate_batch``: the walls' own force laws,
    SIMD over configurations, trigonometry by rotation, threads over chunks.
analysis
    Dominant frequency, peak envelope, amplitude at a time, growth rate, logarithmic
    decrement, damping ratio (shared with the divergence monitor).
presets
    ``ExperimentConfig``, ROS 2 parameter files, ``preset_path``, Froude scaling.
cases
    The paper's Cases 1 to 5.
arrays
    The array type aliases (``FloatArray``, ``FloatOrArray``).
potential_yaw
    The yawed section's potential flow: dipole from the added-mass tensor, images,
    blockage, wall force, Munk moment, their potential.
yaw_dynamics
    Roll and yaw (``YawConfig``, ``CoupledModel``, ``simulate_coupled``); locked yaw is
    the pendulum above, bit for bit.
yaw_batch, yaw_batch_kernel
    ``simulate_yaw_batch``: many roll-yaw runs at once in a compiled (numba) loop, the
    same RK4 as ``simulate_coupled`` expression for expression; locked rows run in
    ``simulate_batch``.
airload_map
    Measured quasi-steady C_Y, C_N, C_D against yaw (CSV, symmetry checks).
stability, stability_check
    Equilibria, complex-step Jacobians, divergence and oscillatory onsets; nonlinear
    runs along a mode.
walls_section (subpackage)
    The box section's exact potential flow between the walls (boundary integral), its
    cached load table and the ``section`` wall model.
yaw_sweeps
    Stability and time-domain sweeps, serial or on dask.distributed.
"""
