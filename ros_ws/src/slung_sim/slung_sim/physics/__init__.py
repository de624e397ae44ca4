"""Pure physics of the slung load: pendulum, walls, yaw, batches, stability, presets.

Nothing here imports rclpy. The simulator and wall_aero nodes and the offline tools
call the same functions. Imports run one way, from the top of this list down:

stability/
    Equilibria, modes and onsets (``modes``), their nonlinear check (``check``) and
    sweeps (``sweeps``).
batch/
    Many runs at once, compiled (numba): ``pendulum.simulate_batch``,
    ``yaw.simulate_yaw_batch`` and ``spatial.simulate_spatial_batch``.
cases
    The paper's Cases 1 to 5.
spatial/
    Roll, pitch and yaw: the box as a rigid body on the sling (``dynamics``,
    ``simulate``, ``stepper``, ``equilibrium`` (the trailing angle), ``modes``,
    ``parameters``, ``walls`` (the 2-D strip models as 3-D wall models)); pitch locked is
    the roll-yaw model bit for bit.
yaw/
    Yaw as a degree of freedom: ``dynamics`` (YawConfig, CoupledModel,
    simulate_coupled; locked yaw is the pendulum bit for bit), ``parameters``,
    ``stepper`` (the nodes' coupled stepper), ``airload_map``.
pendulum/
    The load and its integration: ``load`` (geometry, inertia, equation of motion),
    ``stepper``, ``forcing`` (the yaw stand-ins), ``integrate`` (PendulumStepper,
    simulate, resolve_forcing).
presets
    ``ExperimentConfig``, ROS 2 parameter files, ``preset_path``, Froude scaling.
walls/
    ``models`` (``make_wall_model(name, config)`` for ``none``, ``paper``, ``images``,
    ``images-N``, ``section``, ``closed``), ``force_laws``, ``potential_yaw`` (the yawed
    section's point dipole and images), ``section/`` (the section's exact flow between
    the walls), ``closed/`` (the 3-D box in the closed section: side walls, floor and
    ceiling), ``spatial`` (the contract of a wall model for the load in 3-D).
analysis, arrays
    Frequency, envelope, growth and damping (shared with the monitor); array aliases.
"""
