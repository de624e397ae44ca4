"""The compiled roll-pitch-yaw batch: equal to simulate_spatial to rounding (both schemes,
both loops), its stops, locked pitch = simulate_spatial's locked run, and its errors."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.batch.spatial import simulate_spatial_batch
from slung_sim.physics.pendulum.integrate import StepStatus
from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode
from slung_sim.physics.spatial.simulate import simulate_spatial
from slung_sim.physics.yaw.airload_map import AirloadMap
from slung_sim.physics.yaw.dynamics import FourLegSling, Scheme, YawConfig

#: The brief's bound: relative to each column's largest value, over the whole run.
RELATIVE_TOLERANCE = 1e-12


def _map():
    yaw = np.arange(0.0, 360.0, 10.0)
    beta = np.radians(yaw)
    return AirloadMap(yaw, 0.4 * np.sin(2 * beta) + 0.1 * np.sin(4 * beta),
                      -0.2 * np.sin(2 * beta), 1.0 + 0.3 * np.cos(2 * beta), 0.0276, 0.2217)


def _free(**kwargs):
    return PitchConfig(mode=PitchMode.FREE, **kwargs)


def _variants(base):
    """Every branch: image walls, free air, the paper's (the strip's dipole), both
    sections and slings, all three dampers, an airload map, locked yaw, a fast stream,
    no stream, and a run that ends at a wall."""
    short = base.replace(duration_s=3.0, forcing="none")
    return [
        (short.replace(wall_model="images", freestream_speed_m_s=9.0),
         YawConfig(sling_yaw_stiffness_n_m_per_rad=0.05, initial_yaw_rad=0.3,
                   yaw_damping_n_m_s_per_rad=0.001),
         _free(initial_pitch_rad=0.05, initial_pitch_rate_rad_s=0.2,
               pitch_damping_n_m_s_per_rad=0.01)),
        (short.replace(wall_model="none", initial_angle_rad=0.2),
         YawConfig(initial_yaw_rad=1.2, initial_yaw_rate_rad_s=0.5,
                   four_leg_sling=FourLegSling(0.05, 0.1386, 0.25)),
         _free(drag_coefficient=0.8)),
        (short.replace(wall_model="paper", tunnel_width_m=1.6, damping_n_m_s_per_rad=0.02),
         YawConfig(initial_yaw_rad=0.4, section="ellipse"), _free(initial_pitch_rad=-0.1)),
        (short.replace(wall_model="images", initial_angle_rad=0.2),
         YawConfig(initial_yaw_rad=0.4, airload_map=_map(), sling_yaw_stiffness_n_m_per_rad=0.05),
         _free(initial_pitch_rad=0.1)),
        (short.replace(wall_model="images-8", initial_angle_rad=0.3),
         YawConfig(locked=True), _free(initial_pitch_rad=0.2)),
        (short.replace(wall_model="images", initial_angle_rad=0.1, freestream_speed_m_s=14.0),
         YawConfig(initial_yaw_rad=0.1), _free()),
        (short.replace(wall_model="images", freestream_speed_m_s=0.0),
         YawConfig(initial_yaw_rad=0.2), _free(initial_pitch_rad=0.3)),
        (short.replace(wall_model="images", initial_angle_rad=1.0, initial_rate_rad_s=1.5),
         YawConfig(initial_yaw_rad=1.3), _free(initial_pitch_rate_rad_s=1.0)),
    ]


def _scalar_history(run):
    return np.array([run.swing_angle_rad, run.swing_rate_rad_s, run.pitch_angle_rad,
                     run.pitch_rate_rad_s, run.yaw_angle_rad, run.yaw_rate_rad_s])


def _relative_error(batch_rows, scalar):
    scale = np.maximum(np.max(np.abs(scalar), axis=1, keepdims=True), 1e-300)
    return float(np.max(np.abs(batch_rows - scalar) / scale))


@pytest.mark.parametrize("exact", [True, False], ids=["exact", "simd"])
@pytest.mark.parametrize("scheme", [Scheme.STAGED, Scheme.HELD])
def test_equal_to_simulate_spatial_to_rounding(base, scheme, exact):
    """Both loops (the exact one, libm; the SIMD one, polynomial sin and cos, for the
    strip rows without a map) within 1e-12 of simulate_spatial over 3 s, stops included."""
    variants = _variants(base)
    configs, yaws, pitches = zip(*variants)
    batch = simulate_spatial_batch(configs, yaws, pitches, scheme, keep_steps=True,
                                   exact=exact)
    assert batch.history is not None and batch.time_s is not None
    stopped = 0
    for index, (config, yaw, pitch) in enumerate(variants):
        run = simulate_spatial(config, yaw, pitch, scheme)
        scalar = _scalar_history(run)
        steps = scalar.shape[1] - 1
        assert batch.status[index] == run.status, index
        assert batch.stop_step[index] == steps, index
        assert batch.messages[index] == run.message, index
        assert _relative_error(batch.history[:, :steps + 1, index], scalar) \
            < RELATIVE_TOLERANCE, index
        np.testing.assert_array_equal(batch.history[:, steps:, index],
                                      np.repeat(batch.history[:, steps:steps + 1, index],
                                                batch.history.shape[1] - steps, axis=1))
        np.testing.assert_allclose(batch.final_state[index], scalar[:, -1], rtol=1e-12,
                                   atol=1e-14)
        assert batch.max_abs_swing_rad[index] == pytest.approx(
            np.max(np.abs(scalar[0])), rel=1e-12)
        assert batch.max_abs_pitch_rad[index] == pytest.approx(
            np.max(np.abs(scalar[2])), rel=1e-12)
        assert batch.max_yaw_change_rad[index] == pytest.approx(
            np.max(np.abs(scalar[4] - scalar[4, 0])), rel=1e-12, abs=1e-15)
        offset = config.pendulum.centre_distance_m * np.cos(scalar[2]) * np.sin(scalar[0])
        assert batch.max_lateral_offset_m[index] == pytest.approx(np.max(np.abs(offset)),
                                                                  rel=1e-12)
        stopped += run.status is StepStatus.WALL_CONTACT
    assert stopped >= 1, "a variant must end at a wall"
    np.testing.assert_array_equal(batch.time_s, np.arange(batch.history.shape[1])
                                  * base.dt_s)


@pytest.mark.parametrize("exact", [True, False], ids=["exact", "simd"])
def test_threads_and_neighbours_do_not_change_a_result(base, exact):
    variants = _variants(base)
    # More rows than one SIMD block, so that a row moves between blocks and lanes.
    configs, yaws, pitches = zip(*(variants * 5))
    one = simulate_spatial_batch(configs, yaws, pitches, threads=1, exact=exact)
    many = simulate_spatial_batch(configs, yaws, pitches, threads=3, exact=exact)
    alone = simulate_spatial_batch(configs[2:3], yaws[2], pitches[2], exact=exact)
    np.testing.assert_array_equal(one.final_state, many.final_state)
    np.testing.assert_array_equal(one.status, many.status)
    for repeat in range(5):
        np.testing.assert_array_equal(one.final_state[2 + repeat * len(variants)],
                                      alone.final_state[0])


def test_locked_pitch_is_simulate_spatials_locked_run(base):
    config = base.replace(duration_s=2.0, forcing="none", wall_model="images")
    free_yaw = YawConfig(initial_yaw_rad=0.3, sling_yaw_stiffness_n_m_per_rad=0.05)
    rows = [(config, free_yaw, PitchConfig()), (base.replace(duration_s=2.0),
                                                 YawConfig(locked=True), PitchConfig()),
            (config, free_yaw, _free(initial_pitch_rad=0.1))]
    configs, yaws, pitches = zip(*rows)
    batch = simulate_spatial_batch(configs, yaws, pitches, Scheme.STAGED, keep_steps=True,
                                   exact=True)
    assert batch.history is not None
    for index in (0, 1):
        run = simulate_spatial(*rows[index])
        assert batch.status[index] == run.status
        # simulate_yaw_batch's own agreement with simulate_coupled (numba's libm).
        assert _relative_error(batch.history[0:1, :, index], run.swing_angle_rad[None]) \
            < RELATIVE_TOLERANCE
        np.testing.assert_array_equal(batch.history[2:4, :, index], 0.0)
        np.testing.assert_array_equal(batch.final_state[index, [2, 3]], 0.0)
        assert batch.max_abs_pitch_rad[index] == 0.0
    locked_yaw = simulate_spatial(*rows[0]).yaw_angle_rad
    assert _relative_error(batch.history[4:5, :, 0], locked_yaw[None]) < RELATIVE_TOLERANCE
    np.testing.assert_array_equal(batch.history[4:6, :, 1], 0.0)


def test_no_air_keeps_energy_as_the_scalar_model(base):
    """With no stream, no dampers and free air the batch's spherical pendulum with a
    swivel keeps energy to RK4's error, as the scalar model does (a sanity check of the
    inertia terms: the batch's energy drift equals the scalar's)."""
    from slung_sim.physics.spatial.dynamics import SpatialModel, SpatialState
    config = base.replace(duration_s=5.0, forcing="none", wall_model="none",
                          freestream_speed_m_s=0.0, initial_angle_rad=0.4,
                          initial_rate_rad_s=0.3, dt_s=0.002)
    yaw = YawConfig(initial_yaw_rad=0.5, initial_yaw_rate_rad_s=0.7)
    pitch = _free(initial_pitch_rad=0.3, initial_pitch_rate_rad_s=-0.4)
    batch = simulate_spatial_batch([config], yaw, pitch, keep_steps=True)
    model = SpatialModel(config, yaw, pitch)
    assert batch.history is not None
    energies = [float(np.real(model.energy_j(SpatialState(*batch.history[:, i, 0]))))
                for i in range(0, batch.history.shape[1], 250)]
    assert max(abs(e - energies[0]) for e in energies) < 1e-9 * abs(energies[0])


@pytest.mark.parametrize("change,message", [
    ({"wall_model": "section"}, "wall_model: section with pitch free is not in the compiled"),
    ({"forcing": "wall_derivative"}, "forcing='wall_derivative' with pitch free"),
])
def test_what_the_batch_refuses(base, change, message):
    config = base.replace(forcing="none", duration_s=0.01).replace(**change)
    with pytest.raises(SlungSimError, match=message):
        simulate_spatial_batch([config], YawConfig(), _free())


def test_mismatched_inputs_are_refused(base):
    config = base.replace(forcing="none", duration_s=0.01)
    with pytest.raises(SlungSimError, match="at least one configuration"):
        simulate_spatial_batch([], YawConfig(), _free())
    with pytest.raises(SlungSimError, match="2 configurations but 1 PitchConfigs"):
        simulate_spatial_batch([config, config], YawConfig(), [_free()])
    with pytest.raises(SlungSimError, match="the batch needs dt_s"):
        simulate_spatial_batch([config, config.replace(dt_s=0.002)], YawConfig(), _free())
    with pytest.raises(SlungSimError, match="threads=0"):
        simulate_spatial_batch([config], YawConfig(), _free(), threads=0)


def _closed_available(base, monkeypatch):
    """"" when wall_model closed builds (helper "closed"'s package; until its __init__
    exports the factory, the factory from its section_model), else why not."""
    try:
        import slung_sim.physics.walls.closed as closed
        if not hasattr(closed, "make_closed_section"):
            from slung_sim.physics.walls.closed.section_model import make_closed_section
            monkeypatch.setattr(closed, "make_closed_section", make_closed_section,
                                raising=False)
        from slung_sim.physics.spatial.walls import make_spatial_walls
        make_spatial_walls(base.replace(wall_model="closed", forcing="none"), YawConfig())
    except (ImportError, AttributeError, SlungSimError) as error:
        return str(error)
    return ""


@pytest.mark.parametrize("scheme", [Scheme.STAGED, Scheme.HELD])
def test_closed_section_equal_to_simulate_spatial(base, scheme, monkeypatch):
    why = _closed_available(base, monkeypatch)
    if why:
        pytest.skip(f"wall_model closed not available yet: {why}")
    config = base.replace(wall_model="closed", forcing="none", duration_s=2.0,
                          freestream_speed_m_s=9.0)
    rows = [(config, YawConfig(initial_yaw_rad=0.3, sling_yaw_stiffness_n_m_per_rad=0.05),
             _free(initial_pitch_rad=0.1)),
            # Off mid-height. (An airload map with closed walls: CoupledModel, which
            # SpatialModel builds, refuses it today.)
            (config.replace(box_rest_height_m=0.4), YawConfig(
                initial_yaw_rad=0.2, sling_yaw_stiffness_n_m_per_rad=0.05,
                yaw_damping_n_m_s_per_rad=0.001), _free(initial_pitch_rad=0.2)),
            # Into the side wall.
            (config.replace(initial_angle_rad=1.0, initial_rate_rad_s=1.5),
             YawConfig(initial_yaw_rad=1.3), _free())]
    configs, yaws, pitches = zip(*rows)
    batch = simulate_spatial_batch(configs, yaws, pitches, scheme, keep_steps=True)
    assert batch.history is not None
    for index, row in enumerate(rows):
        run = simulate_spatial(*row, scheme)
        scalar = _scalar_history(run)
        steps = scalar.shape[1] - 1
        assert batch.status[index] == run.status and batch.stop_step[index] == steps
        assert _relative_error(batch.history[:, :steps + 1, index], scalar) \
            < RELATIVE_TOLERANCE
        assert math.isfinite(batch.max_lateral_offset_m[index])
    assert batch.status[2] == StepStatus.WALL_CONTACT
