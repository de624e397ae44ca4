"""Encoder logs as CSV: time and angle, or time and counts, read and written.

A log has a header row naming its columns; lines starting with ``#`` are comments. The
time column and the value column are chosen by name, or found (``auto``) among
:data:`TIME_COLUMNS` and :data:`VALUE_COLUMNS`; a unit given as ``auto`` is read from
the name's suffix (``time_us`` is in microseconds, ``angle_deg`` in degrees, ``counts``
in counts). ``slung-encoder-log`` writes ``time_us,counts`` (the device's own line
format under a header); ``slung-track`` CSVs (``time_s``, ``swing_angle_rad``) and
``slung-render`` truth CSVs read the same way.

A row whose time or value is not a number is skipped and counted, never fatal.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np

from slung_sim.encoder.geometry import EncoderGeometry
from slung_sim.errors import SlungSimError

#: Time columns looked for by ``auto``, in order.
TIME_COLUMNS: tuple[str, ...] = ('time_s', 'time_us', 'time_ms', 'time_ns', 'time')
#: Value columns looked for by ``auto``, in order.
VALUE_COLUMNS: tuple[str, ...] = ('swing_angle_rad', 'angle_rad', 'angle_deg',
                                  'swing_angle_deg', 'counts')
#: Time units and their length [s].
TIME_UNITS: dict[str, float] = {'s': 1.0, 'ms': 1e-3, 'us': 1e-6, 'ns': 1e-9}
#: Value units.
VALUE_UNITS: tuple[str, ...] = ('rad', 'deg', 'counts')


@dataclass(frozen=True)
class EncoderLog:
    """One log's samples in SI units.

    Attributes
    ----------
    time_s : numpy.ndarray
        Sample times on the log's own clock, shape (N,) [s].
    value : numpy.ndarray
        Samples in ``value_unit``, shape (N,).
    value_unit : str
        ``rad``, ``deg`` or ``counts``.
    time_column, value_column : str
        The columns read.
    skipped_rows : int
        Rows skipped because a field was not a number [-].
    path : str
    """

    time_s: np.ndarray
    value: np.ndarray
    value_unit: str
    time_column: str
    value_column: str
    skipped_rows: int
    path: str

    def angle_rad(self, geometry: EncoderGeometry | None = None) -> np.ndarray:
        """The samples as angles [rad]; counts need ``geometry``."""
        if self.value_unit == 'rad':
            return self.value
        if self.value_unit == 'deg':
            return cast(np.ndarray, np.radians(self.value))
        if geometry is None:
            raise SlungSimError(f'{self.path}: column {self.value_column!r} is in counts; '
                                'give counts_per_revolution (and sign, zero offset)')
        return geometry.sign * (self.value - geometry.zero_offset_counts) \
            * geometry.resolution_rad


def _unit_from_suffix(column: str, units: tuple[str, ...] | dict[str, float]) -> str | None:
    if column == 'counts' or column.endswith('_counts'):
        return 'counts' if 'counts' in units else None
    suffix = column.rsplit('_', 1)[-1] if '_' in column else ''
    return suffix if suffix in units else None


def read_encoder_log(path: str | Path, time_column: str = 'auto', time_unit: str = 'auto',
                     value_column: str = 'auto', value_unit: str = 'auto') -> EncoderLog:
    """Read a CSV encoder log; see the module docstring.

    Raises
    ------
    SlungSimError
        A missing file, no header, a column that is not there (naming those that are),
        an unknown unit, or fewer than two usable rows.
    """
    file_path = Path(path)
    if not file_path.is_file():
        raise SlungSimError(f'encoder log {str(file_path)!r} does not exist')
    with file_path.open(newline='') as stream:
        rows = csv.reader(line for line in stream if not line.lstrip().startswith('#'))
        header = [name.strip() for name in next(rows, [])]
        if not header:
            raise SlungSimError(f'encoder log {str(file_path)!r} is empty (no header row)')
        time_name = _pick(file_path, header, time_column, TIME_COLUMNS, 'time')
        value_name = _pick(file_path, header, value_column, VALUE_COLUMNS, 'value')
        t_unit = _unit(file_path, time_name, time_unit, TIME_UNITS, 's')
        v_unit = _unit(file_path, value_name, value_unit, VALUE_UNITS, None)
        t_index, v_index = header.index(time_name), header.index(value_name)
        times: list[float] = []
        values: list[float] = []
        skipped = 0
        for row in rows:
            if not row or all(not cell.strip() for cell in row):
                continue
            try:
                t = float(row[t_index])
                v = float(row[v_index])
            except (IndexError, ValueError):
                skipped += 1
                continue
            if not math.isfinite(t):
                skipped += 1
                continue
            times.append(t)
            values.append(v)
    if len(times) < 2:
        raise SlungSimError(f'encoder log {str(file_path)!r}: {len(times)} usable rows '
                            f'({skipped} skipped); at least 2 are needed')
    return EncoderLog(np.asarray(times) * TIME_UNITS[t_unit], np.asarray(values), v_unit,
                      time_name, value_name, skipped, str(file_path))


def _pick(path: Path, header: list[str], wanted: str, candidates: tuple[str, ...],
          what: str) -> str:
    if wanted != 'auto':
        if wanted not in header:
            raise SlungSimError(f'encoder log {str(path)!r}: no {what} column {wanted!r}; '
                                f'its columns are {header}')
        return wanted
    for name in candidates:
        if name in header:
            return name
    raise SlungSimError(f'encoder log {str(path)!r}: no {what} column among '
                        f'{list(candidates)}; its columns are {header} (name one)')


def _unit(path: Path, column: str, unit: str, units: tuple[str, ...] | dict[str, float],
          fallback: str | None) -> str:
    if unit != 'auto':
        if unit not in units:
            raise SlungSimError(f'unit {unit!r} of column {column!r}: must be one of '
                                f'{", ".join(units)}')
        return unit
    found = _unit_from_suffix(column, units)
    if found is not None:
        return found
    if fallback is not None:
        return fallback
    raise SlungSimError(f'encoder log {str(path)!r}: the unit of column {column!r} is not '
                        f'in its name; give it ({", ".join(units)})')


def write_encoder_log(path: str | Path, time_us: np.ndarray, counts: np.ndarray,
                      comments: tuple[str, ...] = ()) -> None:
    """Write a ``time_us,counts`` log (integer columns), with ``#`` comment lines first."""
    file_path = Path(path)
    with file_path.open('w', newline='') as stream:
        for comment in comments:
            stream.write(f'# {comment}\n')
        stream.write('time_us,counts\n')
        for t, c in zip(np.asarray(time_us, dtype=np.int64),
                        np.asarray(counts, dtype=np.int64)):
            stream.write(f'{t},{c}\n')
