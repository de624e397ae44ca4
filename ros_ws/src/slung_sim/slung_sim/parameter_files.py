"""Read ROS 2 parameter files without ROS: the one reader every package shares.

A ROS 2 parameter file maps node names (or ``/**``) to ``ros__parameters``. The
offline tools read the same files the nodes get through ``--params-file``, so that a
node run and an offline run use the same configuration.
"""
from __future__ import annotations

from collections.abc import Collection
from pathlib import Path
from typing import Any

import yaml

from slung_sim.errors import SlungSimError

PathLike = str | Path


def read_parameter_file(path: PathLike, allowed_names: Collection[str],
                        error_type: type[ValueError] = SlungSimError) -> dict[str, Any]:
    """Return the flat parameters of a ROS 2 parameter file.

    The ``<node or /**>: ros__parameters:`` wrapper is stripped; several node sections
    are merged in file order.

    Parameters
    ----------
    path : str or Path
        The YAML file.
    allowed_names : collection of str
        The parameter names the caller accepts; any other is an error.
    error_type : ValueError subclass
        The caller package's exception type, raised with a message naming the file.

    Raises
    ------
    error_type
        If the file is missing, is not YAML, lacks the wrapper, or has an unknown name.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise error_type(f"parameter file {str(path)!r} cannot be read: {error}") from None
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise error_type(f"parameter file {str(path)!r} is not valid YAML: {error}") from None
    if not isinstance(document, dict) or not document:
        raise error_type(f"parameter file {str(path)!r} must map a node name (e.g. '/**') "
                         f"to 'ros__parameters'")
    params: dict[str, Any] = {}
    for node, section in document.items():
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
            raise error_type(f"parameter file {str(path)!r}: section {node!r} has no "
                             f"'ros__parameters' mapping")
        params.update(section["ros__parameters"])
    unknown = sorted(set(params) - set(allowed_names))
    if unknown:
        raise error_type(f"parameter file {str(path)!r}: unknown parameter(s) {unknown}")
    return params
