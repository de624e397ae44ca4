"""Roll, pitch and yaw: the slung box as a rigid body on a rigid sling (the 3-D pendulum).

Angles as slung_vision/pose/kinematics.py: swing (roll) phi about +x (the stream), pitch
theta about the rolled y axis (positive trailing downstream), yaw psi about the sling
axis (0 = length along the stream). Body rotation ``Rx(phi) Ry(-theta) Rz(psi)``; the box
centre is at ``l (sin theta, cos theta sin phi, -cos theta cos phi)`` from the pivot. With
``pitch_mode: locked`` everything dispatches to :mod:`slung_sim.physics.yaw` (bit for bit).
Derivations: docs/physics.md, "Roll, pitch and yaw". Nothing here imports rclpy.

API (imports run one way: spatial -> yaw -> pendulum -> presets -> walls)
-------------------------------------------------------------------------
parameters
    ``PitchMode`` (StrEnum ``locked``/``free``); ``PitchConfig(mode=PitchMode.LOCKED,
    drag_coefficient=DEFAULT_DRAG_COEFFICIENT, initial_pitch_rad=0.0,
    initial_pitch_rate_rad_s=0.0, pitch_damping_n_m_s_per_rad=0.0)`` (frozen, validated,
    ``.locked``); ``PITCH_PARAMETERS`` {name: (default, description [unit])},
    ``PITCH_PARAMETER_NAMES``, ``PITCH_PARAMETER_CHOICES``,
    ``pitch_config_from_parameters(mapping) -> PitchConfig``,
    ``pitch_parameters(pitch) -> dict``.
walls
    ``StripWalls(config, yaw)``: the 2-D strip models (none, paper, images[-N], section)
    as a :class:`~slung_sim.physics.walls.spatial.SpatialWallModel` (CoupledModel's
    potential flow at the offset c; vertical force 0);
    ``make_spatial_walls(config, yaw) -> SpatialWallModel`` (``closed`` ->
    ``slung_sim.physics.walls.closed.make_closed_section(config, yaw)``, imported lazily).
dynamics
    ``SpatialState(swing_angle_rad, swing_rate_rad_s, pitch_angle_rad, pitch_rate_rad_s,
    yaw_angle_rad, yaw_rate_rad_s)``; ``SpatialLoads(lateral_force_n, vertical_force_n,
    drag_force_n, yaw_moment_n_m, blockage_velocity_ratio, airload_side_force_n,
    potential_j)`` (forces at the box centre along +y, +z, +x [N]; drag's cross-stream
    parts are in the lateral and vertical forces); ``SpatialModel(config, yaw, pitch,
    walls=None)`` with ``loads(state)``, ``accelerations(state, loads) -> (phi'', theta'',
    psi'')``, ``derivative(state) -> SpatialState``, ``energy_j(state)``,
    ``vertical_angular_momentum(state)`` [kg m^2/s], ``generalized_forces(state, loads)``,
    ``mass_matrix(theta, psi)``, ``projected_area_m2(psi)``, ``centre(state)``,
    ``centre_velocity(state)``, ``lateral_offset_m(state)``, ``rise_m(state)``,
    ``contact_margin_m(state)``, ``initial_state()``;
    ``rk4(state, dt, derivative)``;
    ``held_spatial_step(model, state, dt, loads) -> SpatialState`` (RK4, loads held);
    ``held_values(loads) -> SpatialLoads`` (real floats, as held over a step).
simulate
    ``SpatialTrajectory(time_s, swing_angle_rad, swing_rate_rad_s, pitch_angle_rad,
    pitch_rate_rad_s, yaw_angle_rad, yaw_rate_rad_s, lateral_force_n, vertical_force_n,
    drag_force_n, yaw_moment_n_m, status, message)``;
    ``simulate_spatial(config, yaw, pitch, scheme=Scheme.STAGED) -> SpatialTrajectory``
    (``Scheme`` is yaw.dynamics.Scheme; pitch locked = simulate_coupled's run, pitch
    columns 0, vertical and drag NaN); ``spatial_step_end(new, steps, dt, model)``.
stepper
    ``SpatialStepper(config, yaw, pitch)`` (FixedStepper; pitch free), ``step(
    lateral_force_n, vertical_force_n=0.0, drag_force_n=0.0, yaw_moment_n_m=0.0,
    stiffness_n_per_m=0.0) -> StepOutcome``, ``pitch_angle_rad``, ``pitch_rate_rad_s``,
    ``state``, ``continued(config)``; ``SpatialHeldLoads`` (lateral_force_n,
    stiffness_n_per_m, vertical_force_n, drag_force_n, yaw_moment_n_m, pitch_moment_n_m,
    airload_side_force_n, blockage_velocity_ratio, image_positions_m) and
    ``spatial_wall_loads(model, state) -> SpatialHeldLoads`` for wall_aero
    (``.held()`` gives the SpatialLoads a step holds); ``pitch_moment_n_m(model, state,
    loads)``.
equilibrium
    ``trailing_pitch_rad(config, yaw, pitch, yaw_rad=0.0, walls=None) -> float``
    (steady flow, phi = 0; atan(D / W) with side walls only); ``trailing_pitch_of(model,
    yaw_rad=0.0)``; ``trailing_state(config, yaw, pitch, yaw_rad=0.0) -> SpatialState``;
    ``at_trailing_angle(config, yaw, pitch) -> PitchConfig`` (starts there).
modes
    ``spatial_modes(config, yaw, pitch, speeds_m_s, branches=("narrow", "broadside"))
    -> SpatialModesTable`` (per branch and speed: the equilibrium, the 6 eigenvalues of
    the complex-step Jacobian, the growth and frequency of the least stable pair);
    ``spatial_jacobian(model, state) -> ndarray (6, 6)``; ``find_spatial_equilibrium(
    model, (phi, theta, psi)) -> (phi, theta, psi) | None``.
"""
