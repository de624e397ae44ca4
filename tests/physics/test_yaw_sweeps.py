"""Sweeps: dask (embedded LocalCluster) equals serial; the sweep CLI end to end."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics.stability import sweeps as yaw_sweeps
from slung_sim.physics.yaw.airload_map import format_airload_map
from slung_sim.physics.yaw.dynamics import YawConfig
from slung_sim.tools import yaw_sweep_cli


def _same(first, second):
    assert len(first) == len(second)
    for a, b in zip(first, second):
        assert type(a) is type(b)
        for x, y in zip(a, b):
            assert x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))


def _map(tmp_path):
    yaw = np.arange(0.0, 360.0, 10.0)
    beta = np.radians(yaw)
    path = tmp_path / "map.csv"
    path.write_text(format_airload_map(yaw, np.sin(2 * beta), -0.3 * np.sin(2 * beta),
                                       0 * beta, 0.0276, 0.2217, comment="synthetic"))
    return str(path)


@pytest.mark.parametrize("parameter,values", [
    ("tunnel_width_m", [1.0668, 1.6, 2.7432]),
    ("box_width_m", [0.12, 0.16625454545454546, 0.2]),
    ("sling_yaw_stiffness_n_m_per_rad", [0.0, 0.02, 0.08]),
    ("freestream_speed_m_s", [3.0, 9.0]),
    ("airload_map", ["none", "MAP"]),
])
def test_stability_sweep_on_dask_equals_serial(base, tmp_path, parameter, values):
    values = [_map(tmp_path) if v == "MAP" else v for v in values]
    config = base.replace(wall_model="images", damping_n_m_s_per_rad=0.02)
    tasks = yaw_sweeps.sweep_tasks(config, YawConfig(sling_yaw_stiffness_n_m_per_rad=0.03),
                                   parameter, values, np.linspace(0.0, 12.0, 13))
    serial = yaw_sweeps.run_tasks(yaw_sweeps.stability_point, tasks, serial=True,
                                  progress=False)
    distributed = yaw_sweeps.run_tasks(yaw_sweeps.stability_point, tasks, progress=False)
    _same(serial, distributed)
    if parameter == "tunnel_width_m":
        speeds = [p.divergence_speed_m_s for p in serial]
        assert speeds[0] < speeds[1] < speeds[2]


def test_time_domain_sweep_on_dask_equals_serial(base):
    config = base.replace(wall_model="images", initial_angle_rad=0.2, duration_s=12.0,
                          dt_s=0.005)
    tasks = yaw_sweeps.sweep_tasks(config, YawConfig(initial_yaw_rad=0.05,
                                                     sling_yaw_stiffness_n_m_per_rad=0.05),
                                   "freestream_speed_m_s", [2.0, 6.0], [0.0, 1.0])
    serial = yaw_sweeps.run_tasks(yaw_sweeps.time_domain_point, tasks, serial=True,
                                  progress=False)
    distributed = yaw_sweeps.run_tasks(yaw_sweeps.time_domain_point, tasks, progress=False)
    _same(serial, distributed)
    # Below the divergence speed (3.3 m/s) the box stays narrow; above it, it turns.
    assert [p.turned for p in serial] == [False, True]
    for point in serial:
        assert point.roll_frequency_rad_s == pytest.approx(
            config.small_angle_frequency_rad_s, rel=0.05)
    # Narrow and below the divergence speed: the yaw oscillates on the sling spring.
    assert math.isfinite(serial[0].yaw_frequency_rad_s)
    assert 0.0 <= serial[0].swing_at_yaw_extremes <= 1.0


def test_unknown_parameter_and_unreachable_scheduler_are_clear(base):
    with pytest.raises(SlungSimError, match="sweep parameter 'mass_kg'"):
        yaw_sweeps.sweep_tasks(base, YawConfig(), "mass_kg", [1.0], [0.0, 1.0])
    tasks = yaw_sweeps.sweep_tasks(base, YawConfig(), "tunnel_width_m", [2.0], [0.0, 1.0])
    with pytest.raises(SlungSimError, match="cannot connect"):
        yaw_sweeps.run_tasks(yaw_sweeps.stability_point, tasks, scheduler="tcp://127.0.0.1:9",
                             progress=False)


def test_sweep_cli_writes_csv_and_plot(tmp_path, capsys):
    assert yaw_sweep_cli.main(["--parameter", "tunnel_width_m", "--values", "1.0668,2.7432",
                               "--speeds", "0:10:11", "--sling-stiffness", "0.05",
                               "--no-progress", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert printed.splitlines()[0].startswith("parameter,value_label,divergence_speed_m_s")
    assert (tmp_path / "stability_tunnel_width_m.csv").read_text().count("\n") == 3
    assert (tmp_path / "stability_tunnel_width_m.png").stat().st_size > 0
    assert yaw_sweep_cli.main(["--parameter", "wingspan", "--values", "1",
                               "--out", str(tmp_path)]) == 2
    assert "sweep parameter 'wingspan'" in capsys.readouterr().err


def test_an_existing_scheduler_by_address_gives_the_serial_result(base):
    from dask.distributed import LocalCluster
    config = base.replace(wall_model="images")
    tasks = yaw_sweeps.sweep_tasks(config, YawConfig(sling_yaw_stiffness_n_m_per_rad=0.05),
                                   "tunnel_width_m", [1.0668, 2.7432], np.linspace(0, 8, 9))
    serial = yaw_sweeps.run_tasks(yaw_sweeps.stability_point, tasks, serial=True,
                                  progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=":0") as cluster:
        remote = yaw_sweeps.run_tasks(yaw_sweeps.stability_point, tasks,
                                      scheduler=cluster.scheduler_address, progress=False)
    _same(serial, remote)
