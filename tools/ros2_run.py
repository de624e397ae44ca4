"""Find a package's executable exactly as ``ros2 run`` does.

``ros2 run <pkg> <exe>`` (ros2cli's ``ros2run``) asks the ament index for the prefix
that registered ``<pkg>`` as a ``packages`` resource, then runs
``<prefix>/lib/<pkg>/<exe>``, which must be an executable file. There are no ros2cli
wheels, so this module does the same lookup for the ``ros2`` shim in ``tools/bin`` and
for the test harness; on a full ROS 2 install the real ``ros2 run`` finds the same file.
"""
from __future__ import annotations

import os
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_prefix


class ExecutableNotFound(LookupError):
    """The package is not in the ament index, or has no such executable."""


def package_executables(package: str) -> list[str]:
    """List the executables ``ros2 run`` would offer for ``package``.

    Parameters
    ----------
    package : str
        A package name registered in the ament index.

    Returns
    -------
    list of str
        The executable file names in ``<prefix>/lib/<package>/``, sorted.
    """
    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError as exc:
        raise ExecutableNotFound(
            f"package '{package}' is not in the ament index "
            f"(AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')!r}); "
            "run ./setup.sh and source env.sh") from exc
    lib_dir = prefix / 'lib' / package
    if not lib_dir.is_dir():
        return []
    return sorted(p.name for p in lib_dir.iterdir()
                  if p.is_file() and os.access(p, os.X_OK))


def find_executable(package: str, executable: str) -> Path:
    """Return the path ``ros2 run package executable`` would execute.

    Raises
    ------
    ExecutableNotFound
        If the package is not indexed or ``lib/<package>/<executable>`` is missing.
    """
    available = package_executables(package)
    if executable not in available:
        raise ExecutableNotFound(
            f"no executable '{executable}' in package '{package}'; "
            f"it has: {', '.join(available) or 'none'}")
    return Path(get_package_prefix(package)) / 'lib' / package / executable
