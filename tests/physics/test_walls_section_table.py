"""The section's load table: conservative by construction, symmetric, cached, accurate.

A small table (few terms, built in seconds) checks the structure; the presets' own
table (built once a session, or taken from the user's cache) checks the accuracy
against direct solves and the wall model, batch and coupled model built on it.
"""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.walls.section import table as table_module
from slung_sim.physics.walls.section.contour import discretize
from slung_sim.physics.walls.section.loads import section_loads
from slung_sim.physics.walls.section.solver import SectionSolver, State
from slung_sim.physics.walls.section.table import (
    SectionTable,
    TableSpec,
    box_table_spec,
    build_table,
    cached_table,
    load_or_build_table,
    locked_force_and_stiffness,
    node_count_for_gap,
)

LENGTH, WIDTH = 0.22167272727272727, 0.16625454545454546
TUNNEL = 1.0668
SMALL = TableSpec("rectangle", LENGTH, WIDTH, 0.0, TUNNEL, offset_terms=6, yaw_terms=5,
                  locked_terms=8, minimum_gap_m=0.04)
STEP = 1e-20


@pytest.fixture(scope="module")
def small():
    return build_table(SMALL)


def test_the_table_reproduces_its_own_solves(small):
    """Away from the folds' correction (it reaches FOLD_WIDTH_RAD from psi = 0, pi/2)."""
    table, samples = small
    width = table_module.FOLD_WIDTH_RAD
    for sample in samples:
        if not width < sample.yaw_rad < 0.5 * math.pi - width:
            continue
        values = table.evaluate(sample.offset_m, sample.yaw_rad)
        assert values.dipole_per_stream_m2 == pytest.approx(sample.dipole_per_stream_m2,
                                                            rel=1e-11)
        assert values.blockage_velocity_ratio == pytest.approx(
            sample.blockage_velocity_ratio, rel=1e-9)


@pytest.mark.parametrize(("offset", "yaw"), [(0.0, 0.3), (0.2, 0.0), (-0.3, 1.2), (0.1, 2.9),
                                             (0.35, 0.2), (0.4, 0.05), (0.3, 1.5)])
def test_the_loads_are_the_derivatives_of_the_tabulated_potential(small, offset, yaw):
    """Complex-step derivatives of G (through the map, the folds and the Taylor
    continuation near contact) equal the slopes the table returns."""
    table, _ = small
    values = table.evaluate(offset, yaw)
    by_offset = table.evaluate_complex(offset + 1j * STEP, yaw)
    by_yaw = table.evaluate_complex(offset, yaw + 1j * STEP)
    scale = abs(values.dipole_per_stream_m2)
    assert by_offset[0].imag / STEP == pytest.approx(values.slope_offset_m, abs=1e-12 * scale)
    assert by_yaw[0].imag / STEP == pytest.approx(values.slope_yaw_m2, abs=1e-12 * scale)
    folded = min(yaw % math.pi, math.pi - yaw % math.pi)
    width = table_module.FOLD_WIDTH_RAD
    if folded == 0.0 or width < folded < 0.5 * math.pi - width:  # d2G/dc2's documented reach
        assert by_offset[1].imag / STEP == pytest.approx(values.curvature_offset,
                                                         rel=1e-9, abs=1e-12 * scale)


def test_the_table_has_the_flows_symmetries(small):
    table, _ = small
    for offset, yaw in [(0.1, 0.4), (0.25, 1.1), (0.05, 0.02)]:
        here = table.evaluate(offset, yaw)
        mirrored = table.evaluate(-offset, -yaw)
        turned = table.evaluate(offset, yaw + math.pi)
        reversed_ = table.evaluate(offset, -yaw)
        assert mirrored.slope_offset_m == pytest.approx(-here.slope_offset_m, rel=1e-13)
        assert mirrored.slope_yaw_m2 == pytest.approx(-here.slope_yaw_m2, rel=1e-12)
        assert turned.dipole_per_stream_m2 == pytest.approx(here.dipole_per_stream_m2,
                                                            rel=1e-13)
        assert reversed_.slope_yaw_m2 == pytest.approx(-here.slope_yaw_m2, rel=1e-12)
    for offset in (0.0, 0.2, 0.4):
        assert table.evaluate(offset, 0.0).slope_yaw_m2 == 0.0
        assert table.evaluate(offset * 0.9, 0.5 * math.pi).slope_yaw_m2 == pytest.approx(
            0.0, abs=1e-15)
    assert table.evaluate(0.0, 0.7).slope_offset_m == 0.0
    assert math.isnan(table.evaluate(table.contact_offset_m(0.3), 0.3).dipole_per_stream_m2)


def test_the_locked_law_is_the_yaw0_series_and_continues_smoothly_to_contact(small):
    table, _ = small
    contact = table.contact_offset_m(0.0)
    last = contact * math.sin(0.5 * math.pi * table.x_max)
    forces = []
    for offset in (last - 1e-9, last + 1e-9, 0.5 * (last + contact)):
        force, stiffness = locked_force_and_stiffness(offset, 1.0, contact, table.x_max,
                                                      table.locked_row)
        forces.append((force, stiffness))
        assert math.isfinite(force) and force > 0.0
    assert forces[0][0] == pytest.approx(forces[1][0], rel=1e-7)  # continuous across
    assert forces[0][1] == pytest.approx(forces[1][1], rel=1e-6)
    # Past contact (an RK4 stage may go there) the force goes on linearly, finite.
    near = contact * table_module.CONTACT_RATIO_LIMIT
    inside, slope = locked_force_and_stiffness(near * (1 - 1e-12), 1.0, contact, table.x_max,
                                               table.locked_row)
    past, past_slope = locked_force_and_stiffness(contact * 1.01, 1.0, contact, table.x_max,
                                                  table.locked_row)
    assert past_slope == pytest.approx(slope, rel=1e-5)
    assert past == pytest.approx(inside + slope * (contact * 1.01 - near), rel=1e-5)
    assert locked_force_and_stiffness(0.0, 1.0, contact, table.x_max, table.locked_row)[0] == 0


@pytest.mark.parametrize("terms", [8, 7, 2])  # odd and even recurrence lengths
def test_the_batch_kernels_law_pass_is_the_scalar_law_bit_for_bit(small, terms):
    """The kernel's pass over a chunk (the series across configurations) against
    locked_force_and_stiffness, offset by offset: from the centre through the Taylor
    continuation and past contact, and NaN for a non-finite offset."""
    from slung_sim.physics.batch import section_kernel

    table, _ = small
    row = np.ascontiguousarray(table.locked_row[:terms])
    contact = table.contact_offset_m(0.0)
    offsets = np.concatenate([np.linspace(-1.05, 1.05, 301) * contact,
                              [0.0, contact, -contact, math.nan, math.inf]])
    m = offsets.size
    pressure = np.linspace(0.5, 2.0, m)
    force, stiffness = np.empty(m), np.empty(m)
    section_kernel._section_law_pass(row, pressure, np.full(m, contact),
                                      np.full(m, table.x_max), offsets, np.empty((14, m)),
                                      force, stiffness)
    for i, offset in enumerate(offsets):
        expected = locked_force_and_stiffness(float(offset), float(pressure[i]), contact,
                                              table.x_max, row)
        np.testing.assert_array_equal([force[i], stiffness[i]], expected)
    assert np.isnan(force[-2:]).all() and np.isnan(stiffness[-2:]).all()


def test_the_locked_law_is_the_even_chebyshev_series_and_its_derivatives(small):
    """Clenshaw in u = 2 xi^2 - 1 against numpy's T_2k(xi) series, derivatives included."""
    table, _ = small
    contact = table.contact_offset_m(0.0)
    series = np.zeros(2 * table.locked_row.size - 1)
    series[::2] = table.locked_row
    for fraction in (0.0, 0.1, 0.45, 0.8, 0.95):
        offset = fraction * contact * math.sin(0.5 * math.pi * table.x_max)
        x = (2.0 / math.pi) * math.asin(offset / contact)
        x_c = (2.0 / math.pi) / math.sqrt(contact * contact - offset * offset)
        x_cc = x_c * offset / (contact * contact - offset * offset)
        g_x = np.polynomial.chebyshev.chebval(x / table.x_max,
                                              np.polynomial.chebyshev.chebder(series))
        g_xx = np.polynomial.chebyshev.chebval(x / table.x_max,
                                               np.polynomial.chebyshev.chebder(series, 2))
        g_x, g_xx = g_x / table.x_max, g_xx / table.x_max ** 2
        force, stiffness = locked_force_and_stiffness(offset, 1.0, contact, table.x_max,
                                                      table.locked_row)
        scale = abs(g_x * x_c) + 1e-12
        assert force == pytest.approx(g_x * x_c, abs=1e-13 * scale)
        assert stiffness == pytest.approx(g_xx * x_c * x_c + g_x * x_cc, rel=1e-12)


def test_the_section_loop_takes_rk4s_steps_stage_by_stage_bit_for_bit(small, base):
    """The section loop (a stage at a time across the chunk) against the generic chunk
    loop compiled with the scalar law inlined, staged and held, on one table."""
    import numba

    from slung_sim.physics.batch import pendulum_kernel as kernel
    from slung_sim.physics.batch import section_kernel
    from slung_sim.physics.batch.pendulum import simulate_batch

    table, _ = small
    row = np.ascontiguousarray(table.locked_row)

    @numba.njit(inline="always", error_model="numpy")
    def scalar_law(offset, c0, c1, c2, c3, c4, image_count):
        return locked_force_and_stiffness(offset, c0, c1, c2, row)

    generic = kernel._make_chunk_runner(scalar_law)
    config = base.replace(wall_model="section", forcing="wall_derivative", duration_s=1.0)
    configs = [config.replace(initial_angle_rad=a) for a in (0.1, 0.3, -0.5, 0.55)]
    captured = {}

    def capture(model_code, image_count, staged, steps, dt, threads, coefficients,
                history, law_table=None, **arrays):
        captured.update(steps=steps, dt=dt, coefficients=coefficients, arrays=arrays)
    from unittest import mock
    with mock.patch.object(kernel, "run_batch", capture), \
            mock.patch("slung_sim.physics.walls.section.wall_model.cached_table",
                       lambda spec: table):
        simulate_batch(configs)
    inputs = ("length", "lever", "gravity", "damping", "max_offset", "amplitude",
              "frequency", "phase", "gain")
    state = ("angle", "rate", "status", "stop_step", "segment_peak", "last_peak",
             "first_peak", "first_crossing_s", "last_crossing_s", "crossings", "max_abs")
    columns = [np.ascontiguousarray(captured["coefficients"][:, k]) for k in range(5)]
    steps, dt = captured["steps"], captured["dt"]
    for staged in (False, True):
        runs = []
        for section in (False, True):
            arrays = {k: v.copy() for k, v in captured["arrays"].items()}
            history = np.empty((steps + 1, len(configs)))
            history[0] = arrays["angle"]
            values = [arrays[k] for k in inputs + state]
            if section:
                section_kernel.run_section_chunk(row, staged, steps, dt, *columns[:3], *values,
                                          history)
            else:
                generic(0, staged, steps, dt, *columns, *values, history)
            runs.append(history)
        np.testing.assert_array_equal(runs[1], runs[0])


def test_the_batch_groups_configurations_by_table_without_changing_a_result(
        small, base, monkeypatch):
    """Configurations on two tables in one batch: each equals its table's batch alone
    bit for bit, on one thread or several, and simulate to rounding."""
    from slung_sim.physics.batch.pendulum import simulate_batch
    from slung_sim.physics.pendulum.integrate import simulate
    from slung_sim.physics.walls.section import wall_model

    table, _ = small
    other = SectionTable(table.spec, table.coefficients, table.blockage, table.x_max,
                         1.1 * table.locked_row)

    def tables(spec):  # the small table, and a stiffer one for the wider tunnel
        return table if spec.tunnel_width_m == TUNNEL else other

    monkeypatch.setattr(wall_model, "cached_table", tables)
    config = base.replace(wall_model="section", forcing="wall_derivative", duration_s=2.0)
    wide = config.replace(tunnel_width_m=TUNNEL + 1e-9)  # the geometry hardly moves
    configs = [config, wide, config.replace(initial_angle_rad=0.2),
               wide.replace(initial_angle_rad=0.3), config.replace(initial_angle_rad=0.4)]
    for staged in (False, True):
        mixed = simulate_batch(configs, keep_steps=True, staged_forces=staged, threads=1)
        for threads in (2, 3):
            again = simulate_batch(configs, keep_steps=True, staged_forces=staged,
                                   threads=threads)
            np.testing.assert_array_equal(again.swing_angle_rad, mixed.swing_angle_rad)
        for members in ([0, 2, 4], [1, 3]):
            alone = simulate_batch([configs[i] for i in members], keep_steps=True,
                                   staged_forces=staged, threads=2)
            np.testing.assert_array_equal(alone.swing_angle_rad,
                                          mixed.swing_angle_rad[:, members])
            np.testing.assert_array_equal(alone.final_rate_rad_s,
                                          mixed.final_rate_rad_s[members])
    assert not np.array_equal(mixed.swing_angle_rad[:, 0], mixed.swing_angle_rad[:, 1])
    held = simulate_batch(configs, keep_steps=True)
    for i, one in enumerate(configs):
        np.testing.assert_allclose(held.swing_angle_rad[:, i], simulate(one).swing_angle_rad,
                                   rtol=0, atol=1e-12)


def test_the_cache_builds_once_and_rebuilds_a_damaged_or_foreign_file(tmp_path, monkeypatch,
                                                                     small):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    built = []

    def counting(spec):
        built.append(spec)
        return small

    monkeypatch.setattr(table_module, "build_table", counting)
    lines = []
    first = load_or_build_table(SMALL, say=lines.append)
    path = tmp_path / "slung-lab" / "walls_section" / f"{SMALL.key()}.npz"
    assert path.exists() and len(built) == 1 and "building" in lines[0]
    again = load_or_build_table(SMALL)
    assert len(built) == 1
    np.testing.assert_array_equal(again.coefficients, first.coefficients)
    path.write_bytes(b"not a table")
    load_or_build_table(SMALL)
    assert len(built) == 2
    with pytest.raises(SlungSimError, match="was built for"):
        SectionTable.load(path, box_table_spec(LENGTH, WIDTH, 2.0))
    other = SMALL.__class__(**{**SMALL.__dict__, "solver_version": 0})
    assert other.key() != SMALL.key()  # the solver version is part of the key


def test_node_count_grows_as_the_gap_closes():
    section = SMALL.section
    assert node_count_for_gap(section, 0.3) == table_module.MIN_NODES
    assert node_count_for_gap(section, 0.001) == table_module.MAX_NODES
    assert node_count_for_gap(section, 0.004) > node_count_for_gap(section, 0.02)


# -- the presets' table (slow: built once a session unless the user's cache has it) -------
@pytest.fixture(scope="module")
def preset_table(section_cache):
    return cached_table(box_table_spec(LENGTH, WIDTH, TUNNEL))


@pytest.mark.slow
def test_the_presets_table_matches_direct_solves(preset_table):
    """Force and moment against direct solves at states from the centre to 2 cm from a
    wall (relative to the local value, floored at the value at c = 0.1 h): within 1e-3,
    and the yaw-0 series (the locked model) within 1e-4 to a 2 cm gap."""
    table = preset_table
    section = table.spec.section
    rng = np.random.default_rng(7)
    solvers = {}
    floor = 1e-3  # |F| per rho U^2 near c = 0.1 h [N/m]
    for _ in range(12):
        yaw = rng.uniform(0.0, math.pi)
        contact = table.contact_offset_m(yaw)
        offset = rng.uniform(-1.0, 1.0) * (contact - 0.02)
        count = node_count_for_gap(section, contact - abs(offset))
        solver = solvers.setdefault(count, SectionSolver(discretize(section, count), TUNNEL))
        direct = section_loads(solver, State(offset, yaw), 1.0, 1.0)
        values = table.evaluate(offset, yaw)
        force, moment = math.pi * values.slope_offset_m, math.pi * values.slope_yaw_m2
        assert abs(force - direct.lateral_force_n_per_m) < 1e-3 * max(
            abs(direct.lateral_force_n_per_m), floor)
        assert abs(moment - direct.yaw_moment_n_m_per_m) < 1e-3 * max(
            abs(direct.yaw_moment_n_m_per_m), floor)
    contact = table.contact_offset_m(0.0)
    for offset in np.linspace(0.1, 1.0, 6) * (contact - 0.02):
        count = node_count_for_gap(section, contact - offset)
        solver = solvers.setdefault(count, SectionSolver(discretize(section, count), TUNNEL))
        direct = section_loads(solver, State(float(offset), 0.0), 1.0, 1.0)
        force, _ = locked_force_and_stiffness(float(offset), math.pi, contact, table.x_max,
                                              table.locked_row)
        assert force == pytest.approx(direct.lateral_force_n_per_m, rel=1e-4)


@pytest.mark.slow
def test_section_wall_model_runs_offline_in_the_batch_and_coupled(preset_table, base):
    """`section` through make_wall_model, simulate, simulate_batch and CoupledModel: the
    WallForce fields, the batch equal to simulate to rounding, energy conserved."""
    from slung_sim.physics.batch.pendulum import simulate_batch
    from slung_sim.physics.pendulum.integrate import simulate
    from slung_sim.physics.walls.base import MODEL_SECTION, parse_wall_model_name
    from slung_sim.physics.walls.models import make_wall_model
    from slung_sim.physics.yaw.dynamics import CoupledModel, YawConfig
    from slung_sim.physics.yaw.dynamics import State as YawState

    assert parse_wall_model_name("section") == (MODEL_SECTION, 0)
    config = base.replace(wall_model="section", forcing="wall_derivative", duration_s=3.0)
    model = make_wall_model("section", config)
    result = model.evaluate(0.3)
    assert result.model_code == MODEL_SECTION and result.model_name == "section"
    assert math.isnan(result.positive_wall_force_n) and result.image_positions_m.size == 0
    c = result.lateral_offset_m
    solver = SectionSolver(discretize(preset_table.spec.section, 800), TUNNEL)
    direct = section_loads(solver, State(c, 0.0), config.freestream_speed_m_s,
                           config.air_density_kg_m3)
    assert result.lateral_force_n == pytest.approx(
        direct.lateral_force_n_per_m * config.box_height_m, rel=1e-4)
    assert result.blockage_velocity_ratio == pytest.approx(direct.blockage_velocity_ratio,
                                                           rel=1e-5)
    offline = simulate(config)
    batch = simulate_batch([config, config.replace(initial_angle_rad=0.2)], keep_steps=True)
    np.testing.assert_allclose(batch.swing_angle_rad[:, 0], offline.swing_angle_rad,
                               rtol=0, atol=1e-12)
    coupled = CoupledModel(config.replace(forcing="none"), YawConfig(
        sling_yaw_stiffness_n_m_per_rad=0.05))
    state = YawState(0.3, 0.0, 0.4, 0.0)
    loads = coupled.aero(state)
    step = 1e-20
    shifted = coupled.aero(state._replace(swing_angle_rad=0.3 + 1j * step))
    potential_slope = shifted.potential_j.imag / step  # dV/dtheta = -F l cos(theta)
    assert potential_slope == pytest.approx(
        -loads.lateral_force_n.real * coupled.length_m * math.cos(0.3), rel=1e-10)
