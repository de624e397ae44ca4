"""``slung-speed-sweep --graph``: each speed's run through the ROS graph, recorded, then read.

Each run is one ``slung-closed-loop`` (simulator, wall_aero, monitors and recorder as
separate processes; lockstep or real time) on a parameter file of the preset at that
speed and disturbance (Case 2, the preset's walls as the image series, or Case 1 in free
air, with free yaw); its bag is read back (:mod:`slung_sim.modal.recorded`) and
identified like any recorded run. Each run's directory stays under ``<out>/graph_runs``.
"""
from __future__ import annotations

import math
import signal
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from slung_sim.errors import SlungSimError
from slung_sim.modal.identify import Identification, identify_modes
from slung_sim.modal.recorded import read_run
from slung_sim.modal.sweep import Disturbance, SpeedPoint, SweepTask
from slung_sim.physics import presets

#: Longest wait for an interrupted slung-closed-loop to stop its graph [s].
TEARDOWN_TIMEOUT_S: float = 60.0


def _graph_run(task: SweepTask, disturbance: Disturbance, directory: Path, mode: str,
               yaw_flags: Sequence[str], free_air: bool) -> Identification:
    directory.mkdir(parents=True, exist_ok=True)
    config = task.config.replace(freestream_speed_m_s=task.speed_m_s,
                                 initial_angle_rad=disturbance.swing_rad, initial_rate_rad_s=0.0,
                                 duration_s=disturbance.duration_s, dt_s=disturbance.dt_s)
    preset = directory / "preset.yaml"
    preset.write_text(presets.format_parameter_file(
        config.to_parameters(), header=f"slung-speed-sweep --graph at {task.speed_m_s!r} m/s"))
    command = [sys.executable, "-m", "slung_sim.tools.closed_loop.run",
               "--case", "1" if free_air else "2", "--preset", str(preset), "--mode", mode,
               "--yaw", "free", "--initial-yaw-deg", repr(math.degrees(disturbance.yaw_rad)),
               "--out-dir", str(directory), "--no-plot", *yaw_flags]
    log = directory / "closed_loop.log"
    with log.open("w") as stream:
        # In its own session, so that a terminal's Ctrl-C reaches it once, from here: a
        # second SIGINT during its teardown would cut the teardown short.
        process = subprocess.Popen(command, stdout=stream, stderr=subprocess.STDOUT,
                                   start_new_session=True)
        try:
            code = process.wait()
        except KeyboardInterrupt:
            # Let slung-closed-loop stop its graph (SIGINT, then SIGKILL of each node's
            # group) rather than kill it and orphan the nodes.
            process.send_signal(signal.SIGINT)
            try:
                process.wait(TEARDOWN_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
            raise
    if code == 130:
        raise KeyboardInterrupt
    bags = sorted(directory.glob("closed_loop_*/bag"))
    if code != 0 or not bags:
        tail = log.read_text().strip().splitlines()[-1:] or ["(no output)"]
        raise SlungSimError(f"the graph run at {task.speed_m_s:.4g} m/s failed (status {code}): "
                            f"{tail[0]} (log: {log})")
    run = read_run(bags[-1], task.speed_m_s)
    return identify_modes(run.time_s, run.channels)


def graph_points(tasks: Sequence[SweepTask], out: Path, mode: str, yaw_flags: Sequence[str],
                 free_air: bool, say: bool = True) -> list[SpeedPoint]:
    """Every task through the graph (and its smaller twin where asked), identified."""
    points = []
    for task in tasks:
        name = f"{task.speed_m_s:.4f}mps"
        if say:
            print(f"[slung-speed-sweep] graph run at {task.speed_m_s:.4g} m/s ({mode})",
                  flush=True)
        first = _graph_run(task, task.disturbance.scaled(1.0), out / "graph_runs" / name,
                           mode, yaw_flags, free_air)
        smaller = None
        if task.disturbance.second_amplitude > 0.0:
            smaller = _graph_run(task, task.disturbance.scaled(task.disturbance.second_amplitude),
                                 out / "graph_runs" / f"{name}_small", mode, yaw_flags, free_air)
        points.append(SpeedPoint(task.speed_m_s, first, smaller))
    return points
