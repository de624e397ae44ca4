"""The compiled roll-yaw batch: equal to simulate_coupled, locked = simulate_batch, energy."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics import cases
from slung_sim.physics.batch.pendulum import simulate_batch
from slung_sim.physics.batch.yaw import simulate_yaw_batch
from slung_sim.physics.pendulum.integrate import StepStatus
from slung_sim.physics.yaw.airload_map import AirloadMap
from slung_sim.physics.yaw.dynamics import (
    CoupledModel,
    FourLegSling,
    Scheme,
    State,
    YawConfig,
    simulate_coupled,
)

EPSILON = float(np.finfo(float).eps)


def _map():
    yaw = np.arange(0.0, 360.0, 10.0)
    beta = np.radians(yaw)
    return AirloadMap(yaw, 0.4 * np.sin(2 * beta) + 0.1 * np.sin(4 * beta),
                      -0.2 * np.sin(2 * beta), 1.0 + 0.3 * np.cos(2 * beta), 0.0276, 0.2217)


def _variants(base):
    """Every branch of the model: walls and free air, both sections, both slings, the
    dampers, an airload map, a fast stream, and a run that ends at a wall."""
    short = base.replace(duration_s=3.0)
    return [
        (short.replace(wall_model="images", initial_angle_rad=0.45),
         YawConfig(initial_yaw_rad=0.3)),
        (short.replace(wall_model="none", initial_angle_rad=0.2),
         YawConfig(initial_yaw_rad=1.2, initial_yaw_rate_rad_s=0.5,
                   four_leg_sling=FourLegSling(0.05, 0.1386, 0.25))),
        (short.replace(wall_model="images", tunnel_width_m=1.6),
         YawConfig(initial_yaw_rad=0.4, section="ellipse", sling_yaw_stiffness_n_m_per_rad=0.05,
                   yaw_damping_n_m_s_per_rad=0.01)),
        (short.replace(wall_model="images", initial_angle_rad=0.2, damping_n_m_s_per_rad=0.02),
         YawConfig(initial_yaw_rad=0.4, airload_map=_map(),
                   sling_yaw_stiffness_n_m_per_rad=0.05)),
        (short.replace(wall_model="images", initial_angle_rad=0.1, freestream_speed_m_s=12.0),
         YawConfig(initial_yaw_rad=0.1)),
        (short.replace(wall_model="images", initial_angle_rad=1.0, initial_rate_rad_s=1.5),
         YawConfig(initial_yaw_rad=1.3)),
    ]


def _scalar_history(run):
    return np.array([run.swing_angle_rad, run.swing_rate_rad_s, run.yaw_angle_rad,
                     run.yaw_rate_rad_s])


@pytest.mark.parametrize("exact", [True, False])
@pytest.mark.parametrize("scheme", [Scheme.STAGED, Scheme.HELD])
def test_batch_equals_the_scalar_integrator_step_for_step(base, scheme, exact):
    """Same equations, same RK4, every expression in the same order, so the only possible
    difference is the last bit of sin, cos and tan: numba's libm against numpy's
    (exact=True), or the SIMD loop's polynomials, within 2 ulp of libm, and its
    2 sin(psi) cos(psi) for sin(2 psi) (exact=False). Such a few-ulp difference at one
    step stays O(eps) per step in these runs and adds up at most linearly: the bound is
    steps * eps * (1 + |state|), 6.7e-13 relative over these 3000 steps. (The exact
    path agrees bit for bit on the reference machine: docs/benchmarks.md.)"""
    variants = _variants(base)
    batch = simulate_yaw_batch([c for c, _ in variants], [y for _, y in variants], scheme,
                               keep_steps=True, exact=exact)
    steps = variants[0][0].step_count
    assert batch.status[-1] == StepStatus.WALL_CONTACT  # the stop branch is exercised
    for i, (config, yaw) in enumerate(variants):
        run = simulate_coupled(config, yaw, scheme)
        expected = _scalar_history(run)
        got = batch.history[:, :run.time_s.size, i]
        bound = steps * EPSILON * (1.0 + np.max(np.abs(expected), axis=1, keepdims=True))
        assert np.all(np.abs(got - expected) <= bound), (i, np.max(np.abs(got - expected)))
        assert batch.status[i] == run.status
        assert batch.stop_step[i] == run.time_s.size - 1
        assert batch.messages[i] == run.message
        np.testing.assert_array_equal(batch.final_state[i], got[:, -1])
        # A stopped run's later rows repeat its last state.
        assert np.all(batch.history[:, run.time_s.size:, i] == got[:, -1:])
        assert batch.max_abs_swing_rad[i] == np.max(np.abs(got[0]))
        assert batch.max_yaw_change_rad[i] == np.max(np.abs(got[2] - got[2, 0]))


@pytest.mark.parametrize("exact", [True, False])
@pytest.mark.parametrize("scheme", [Scheme.STAGED, Scheme.HELD])
def test_the_result_does_not_depend_on_threads_or_neighbours(base, scheme, exact):
    """Both loops step configurations side by side (the exact one a loop over them per
    RK4 stage, the SIMD one in vector lanes), some stopping early: each one's run is
    still its own, bit for bit."""
    variants = _variants(base)
    configs, yaws = [c for c, _ in variants], [y for _, y in variants]
    one = simulate_yaw_batch(configs, yaws, scheme, threads=1, keep_steps=True, exact=exact)
    two = simulate_yaw_batch(configs, yaws, scheme, threads=2, keep_steps=True, exact=exact)
    assert np.array_equal(one.history, two.history)
    assert np.array_equal(one.status, two.status)
    for i in range(len(configs)):
        alone = simulate_yaw_batch(configs[i:i + 1], yaws[i:i + 1], scheme, keep_steps=True,
                                   exact=exact)
        assert np.array_equal(alone.history[:, :, 0], one.history[:, :, i]), i
        assert alone.status[0] == one.status[i] and alone.stop_step[0] == one.stop_step[i]


def test_the_simd_sin_and_cos_are_within_two_ulp_of_libm():
    """yaw_batch_vector.sin_cos against libm over the angles a run can reach (1e6 rad is
    160 000 turns), at the quadrant boundaries and at 0: 2 ulp, and next to a zero of
    sin or cos 1e-25 absolutely (pi/2 is carried to 99 bits in the reduction)."""
    from slung_sim.physics.batch.yaw_vector import sin_cos

    rng = np.random.default_rng(3)
    angles = np.concatenate([rng.uniform(-4.0, 4.0, 20000), rng.uniform(-1e6, 1e6, 5000),
                             np.arange(-40, 41) * (math.pi / 4.0), [0.0, -0.0, 1e-300]])
    for angle in angles:
        sine, cosine = sin_cos(float(angle))
        for got, want in ((sine, math.sin(angle)), (cosine, math.cos(angle))):
            assert abs(got - want) <= 2.0 * math.ulp(want) + 1e-25, (angle, got, want)
    assert sin_cos(0.0) == (0.0, 1.0)


@pytest.mark.parametrize("case,wall_model", [(4, "paper"), (4, "images"), (4, "images-4"),
                                             (3, "none"), (2, "paper")])
def test_locked_yaw_is_the_existing_batch_exactly(base, case, wall_model):
    configs = [cases.case_config(case, base.replace(duration_s=5.0), wall_model=wall_model)
               .replace(**changes) for changes in
               ({}, {"tunnel_width_m": 1.5}, {"box_width_m": 0.2078}, {"initial_angle_rad": 1.05})]
    # Locked and free rows mixed in one call: each keeps its own model.
    free = base.replace(wall_model="images", duration_s=5.0)
    yaws = [YawConfig(locked=True)] * len(configs) + [YawConfig(initial_yaw_rad=0.3)]
    batch = simulate_yaw_batch([*configs, free], yaws, keep_steps=True)
    existing = simulate_batch(configs, keep_steps=True)
    rows = slice(0, len(configs))
    assert np.array_equal(batch.status[rows], existing.status)
    assert np.array_equal(batch.stop_step[rows], existing.stop_step)
    assert np.array_equal(batch.final_state[rows, 0], existing.final_angle_rad)
    assert np.array_equal(batch.final_state[rows, 1], existing.final_rate_rad_s)
    assert np.array_equal(batch.history[0, :, rows], existing.swing_angle_rad)
    assert np.all(batch.history[2:, :, rows] == 0.0) and np.all(batch.final_state[rows, 2:] == 0.0)
    assert np.array_equal(batch.max_abs_swing_rad[rows], existing.max_abs_angle_rad)
    assert np.array_equal(batch.final_state[-1],
                          simulate_yaw_batch([free], YawConfig(initial_yaw_rad=0.3)).final_state[0])


def test_a_narrow_box_without_yaw_stays_unyawed(base):
    """psi = psi' = 0 is invariant (no cross-stream dipole, no Munk moment, no inertial
    coupling at psi = 0): the free model keeps psi exactly 0 while the box swings."""
    config = base.replace(wall_model="images", initial_angle_rad=0.4, duration_s=10.0)
    batch = simulate_yaw_batch([config], YawConfig(), keep_steps=True)
    assert batch.status[0] == StepStatus.OK
    assert np.all(batch.history[2:] == 0.0)
    assert np.ptp(batch.history[0]) > 0.7


@pytest.mark.slow
def test_energy_is_conserved_with_walls_and_yaw_over_50_s(base):
    """No damping, no map: the loads derive from a potential (docs/physics.md), so RK4
    conserves T + V up to its O(dt^4) drift, 1e-9 of E at dt = 2 ms as in the scalar test."""
    config = base.replace(wall_model="images", initial_angle_rad=0.45, duration_s=50.0,
                          dt_s=0.002)
    yaws = [YawConfig(initial_yaw_rad=0.3),
            YawConfig(initial_yaw_rad=1.2, initial_yaw_rate_rad_s=0.5,
                      four_leg_sling=FourLegSling(0.05, 0.1386, 0.25)),
            YawConfig(initial_yaw_rad=0.4, section="ellipse",
                      sling_yaw_stiffness_n_m_per_rad=0.05)]
    batch = simulate_yaw_batch([config] * len(yaws), yaws, keep_steps=True)
    assert np.all(batch.status == StepStatus.OK)
    for i, yaw in enumerate(yaws):
        model = CoupledModel(config, yaw)
        states = batch.history[:, ::25, i]
        energy = np.array([float(np.real(model.energy_j(State(*s)))) for s in states.T])
        assert np.ptp(states[2]) > 0.5  # yaw really moves
        assert np.max(np.abs(energy - energy[0])) < 1e-9 * energy[0]


def test_bad_batches_are_refused_with_a_reason(base):
    config = base.replace(duration_s=1.0)
    with pytest.raises(SlungSimError, match="at least one configuration"):
        simulate_yaw_batch([], YawConfig())
    with pytest.raises(SlungSimError, match="2 configurations but 1 YawConfigs"):
        simulate_yaw_batch([config, config], [YawConfig()])
    with pytest.raises(SlungSimError, match=r"configuration 1 has dt_s=0\.002"):
        simulate_yaw_batch([config, config.replace(dt_s=0.002)], YawConfig())
    with pytest.raises(SlungSimError, match="configuration 0: forcing='wall_derivative'"):
        simulate_yaw_batch([config.replace(forcing="wall_derivative")], YawConfig())
    with pytest.raises(SlungSimError, match="threads=0"):
        simulate_yaw_batch([config], YawConfig(), threads=0)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_a_blow_up_stops_as_the_scalar_run_does(base):
    """theta'^2 overflows in the inertial coupling: the first step is non-finite, and
    both keep the initial state and say so."""
    config = base.replace(wall_model="none", duration_s=0.01, initial_angle_rad=0.0,
                          initial_rate_rad_s=1e160)
    yaw = YawConfig(initial_yaw_rad=0.3)
    run = simulate_coupled(config, yaw)
    batch = simulate_yaw_batch([config], yaw)
    assert run.status is StepStatus.BLEW_UP and batch.status[0] == StepStatus.BLEW_UP
    assert batch.stop_step[0] == 0 and batch.messages[0] == run.message
    np.testing.assert_array_equal(batch.final_state[0], _scalar_history(run)[:, -1])
    # Beside a run that goes on, in the same chunk: neither disturbs the other.
    calm = config.replace(initial_rate_rad_s=0.5)
    pair = simulate_yaw_batch([config, calm], yaw, threads=1)
    assert list(pair.status) == [StepStatus.BLEW_UP, StepStatus.OK]
    np.testing.assert_array_equal(pair.final_state[0], batch.final_state[0])
    np.testing.assert_array_equal(pair.final_state[1],
                                  simulate_yaw_batch([calm], yaw).final_state[0])


def test_time_domain_sweep_points_are_those_of_the_scalar_runs(base):
    """yaw_sweeps.time_domain_point runs free yaw in the batch kernel: its points are
    exactly those of simulate_coupled's trajectories (a turning and a narrow variant,
    and one that reaches a wall)."""
    from slung_sim.physics.stability import sweeps as yaw_sweeps
    config = base.replace(wall_model="images", initial_angle_rad=0.2, duration_s=12.0,
                          dt_s=0.005)
    tasks = yaw_sweeps.sweep_tasks(config, YawConfig(initial_yaw_rad=0.05,
                                                     sling_yaw_stiffness_n_m_per_rad=0.05),
                                   "freestream_speed_m_s", [2.0, 6.0], [0.0, 1.0])
    tasks += yaw_sweeps.sweep_tasks(config.replace(initial_angle_rad=1.0,
                                                   initial_rate_rad_s=1.5),
                                    YawConfig(initial_yaw_rad=1.3), "tunnel_width_m",
                                    [1.0668], [0.0])
    for task in tasks:
        run = simulate_coupled(task.config, task.yaw)
        expected = yaw_sweeps.trajectory_point(task, run.status.label, run.time_s,
                                               run.swing_angle_rad, run.yaw_angle_rad)
        got = yaw_sweeps.time_domain_point(task)
        assert [type(x) for x in got] == [type(x) for x in expected]
        assert all(a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))
                   for a, b in zip(got, expected)), (got, expected)
    assert got.status == "wall_contact"


def test_the_batch_modules_import_neither_rclpy_nor_dask():
    import subprocess
    import sys
    from pathlib import Path
    source = Path(__file__).resolve().parents[2] / "ros_ws" / "src" / "slung_sim"
    code = ("import sys; import slung_sim.physics.batch.yaw, slung_sim.physics.batch.yaw_kernel; "
            "sys.exit(int('rclpy' in sys.modules) + 2 * int('distributed' in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], check=False,
                            env={"PYTHONPATH": str(source)}, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
