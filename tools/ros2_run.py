"""The executable lookup of ``ros2 run``, for scripts outside the packages (benchmarks).

It lives in ``slung_sim.ros_common.processes``; this module only re-exports it.
"""
from __future__ import annotations

from slung_sim.ros_common.processes import ExecutableNotFound, find_executable, package_executables  # noqa: F401
