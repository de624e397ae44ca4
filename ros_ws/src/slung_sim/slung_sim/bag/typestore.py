"""A rosbags typestore that knows ROS 2 Jazzy and the project's messages.

Every bag the project writes embeds the message definitions it was written with, and
every reader, recovery and test decodes through this one typestore, so the project's
``.msg`` files are parsed in exactly one place.

The ``.msg`` files are taken from the installed ``share/slung_interfaces/msg`` (the ament
index, when ``ament_index_python`` is importable and the package is installed) and
otherwise from the source tree next to this package, so that pure tests run without a
built workspace.
"""
from __future__ import annotations

import contextlib
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from slung_sim.errors import SlungSimError

#: The interface package whose messages are registered.
INTERFACE_PACKAGE: str = 'slung_interfaces'

#: The messages the project defines; each must be found, or the typestore is refused.
PROJECT_MESSAGE_NAMES: tuple[str, ...] = (
    'LoadState', 'WallForce', 'TrackedAngle', 'DragEstimate', 'DivergenceStatus',
    'FreestreamSpeed')

#: The source-tree fallback: ros_ws/src/slung_interfaces/msg, relative to this module
#: (ros_ws/src/slung_sim/slung_sim/bag/typestore.py).
SOURCE_MSG_DIR: Path = Path(__file__).resolve().parents[3] / INTERFACE_PACKAGE / 'msg'


def find_message_dir() -> Path:
    """Return the directory holding the project's ``.msg`` files.

    Returns
    -------
    pathlib.Path
        ``<prefix>/share/slung_interfaces/msg`` when the package is installed and
        ``ament_index_python`` is importable, else the source tree's ``msg`` directory.

    Raises
    ------
    SlungSimError
        When neither directory holds every message of ``PROJECT_MESSAGE_NAMES``.
    """
    candidates: list[Path] = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        # Not installed, or no AMENT_PREFIX_PATH (a pure run): use the source tree.
        with contextlib.suppress(PackageNotFoundError, OSError):
            candidates.append(Path(get_package_share_directory(INTERFACE_PACKAGE)) / 'msg')
    except ImportError:
        # Pure use without the ROS wheels: the source tree is the only place.
        pass
    candidates.append(SOURCE_MSG_DIR)
    for directory in candidates:
        if all((directory / f'{name}.msg').is_file() for name in PROJECT_MESSAGE_NAMES):
            return directory
    raise SlungSimError(
        f'message definitions: no directory holds all of {list(PROJECT_MESSAGE_NAMES)} '
        f'as .msg files; looked in {[str(c) for c in candidates]}')


@lru_cache(maxsize=1)
def project_typestore() -> Typestore:
    """Return the shared typestore: ROS 2 Jazzy plus the project's messages.

    Returns
    -------
    rosbags.typesys.store.Typestore
        A typestore in which ``slung_interfaces/msg/<Name>`` is registered for every
        name of ``PROJECT_MESSAGE_NAMES``; the same object on every call.

    Raises
    ------
    SlungSimError
        When a ``.msg`` file is missing or does not parse.
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    directory = find_message_dir()
    types = {}
    for name in PROJECT_MESSAGE_NAMES:
        path = directory / f'{name}.msg'
        typename = f'{INTERFACE_PACKAGE}/msg/{name}'
        try:
            types.update(get_types_from_msg(path.read_text(encoding='utf-8'), typename))
        except Exception as exc:  # rosbags raises its own parser errors
            raise SlungSimError(
                f'message definition {typename}: {path} does not parse: {exc}') from exc
    store.register(types)
    for name in PROJECT_MESSAGE_NAMES:
        typename = f'{INTERFACE_PACKAGE}/msg/{name}'
        if typename not in store.fielddefs:
            raise SlungSimError(f'message definition {typename}: not registered from {directory}')
    return store


def register_message_definition(store: Typestore, msgtype: str, msgdef: str) -> None:
    """Register a type from a bag's embedded definition if the store lacks it.

    Parameters
    ----------
    store
        The typestore to extend (usually a copy made by ``typestore_for_bag``).
    msgtype
        Type name, ``pkg/msg/Name``.
    msgdef
        The definition as embedded in a bag (``ros2msg`` text, with the dependencies
        after ``====`` separators as rosbag2 and rosbags write it).

    Raises
    ------
    SlungSimError
        When the type is unknown and the definition is empty or does not parse.
    """
    if msgtype in store.fielddefs:
        return
    if not msgdef.strip():
        raise SlungSimError(
            f'message type {msgtype!r}: unknown to the typestore and the bag embeds '
            'no definition for it')
    try:
        store.register(get_types_from_msg(msgdef, msgtype))
    except Exception as exc:
        raise SlungSimError(
            f'message type {msgtype!r}: the embedded definition does not parse: {exc}') from exc
