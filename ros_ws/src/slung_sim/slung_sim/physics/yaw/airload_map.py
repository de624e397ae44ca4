"""Quasi-steady airload maps: measured C_Y, C_N, C_D of the box against yaw, from a CSV.

A map stands for what potential flow misses (separated flow). The file format, the
symmetry checks and what a map changes in the model are in docs/physics.md, "Airload
maps". Interpolation is a periodic cubic spline over 360 deg, evaluated so that a
complex yaw works (complex-step derivatives).
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple, cast

import numpy as np
from scipy.interpolate import CubicSpline

from slung_sim.errors import SlungSimError

#: The header row of a map file.
MAP_COLUMNS: tuple[str, ...] = ("yaw_deg", "C_Y", "C_N", "C_D")
#: Metadata keys (``# key: value`` lines before the header), both required.
MAP_METADATA_KEYS: tuple[str, ...] = ("reference_area_m2", "reference_length_m")
#: A symmetry holds when the mismatch is within this fraction of the coefficient's range.
SYMMETRY_TOLERANCE: float = 0.02
_FULL_TURN = 2.0 * math.pi


class AirloadCoefficients(NamedTuple):
    """Wind-axis coefficients at one effective sideslip [-].

    side: C_Y, along ``e_z x e_wind``; yaw_moment: C_N about +z, on ``q S l_ref``;
    drag: C_D, along the relative wind.
    """

    side: complex
    yaw_moment: complex
    drag: complex


class _PeriodicSpline:
    """A periodic cubic spline whose evaluation accepts a complex abscissa."""

    def __init__(self, angles_rad: np.ndarray, values: np.ndarray) -> None:
        x = np.append(angles_rad, angles_rad[0] + _FULL_TURN)
        y = np.append(values, values[0])
        spline = CubicSpline(x, y, bc_type="periodic")
        self._breaks = spline.x
        self._coefficients = spline.c
        self._start = float(x[0])

    @property
    def breaks(self) -> np.ndarray:
        """The break points [rad], the first one the start of the period."""
        return cast(np.ndarray, self._breaks)

    @property
    def coefficients(self) -> np.ndarray:
        """Cubic coefficients per piece, shape (4, pieces), highest power first."""
        return cast(np.ndarray, self._coefficients)

    def __call__(self, angle_rad: complex) -> complex:
        real = float(np.real(angle_rad))
        turns = math.floor((real - self._start) / _FULL_TURN)
        shifted = angle_rad - turns * _FULL_TURN
        index = int(np.clip(np.searchsorted(self._breaks, np.real(shifted), side="right") - 1,
                            0, self._breaks.size - 2))
        local = shifted - self._breaks[index]
        c = self._coefficients[:, index]
        # numpy's scalar arithmetic is typed Any; the value is a (complex-step) scalar.
        return cast(complex, ((c[0] * local + c[1]) * local + c[2]) * local + c[3])


class AirloadMap:
    """A validated map: coefficients against the effective sideslip beta [rad].

    Parameters
    ----------
    yaw_deg, side, yaw_moment, drag : ndarray, shape (n,)
        The table, yaw strictly increasing over less than 360 deg.
    reference_area_m2, reference_length_m : float
        S and l_ref of the coefficients.
    source : str
        Where it came from (for messages).

    Raises
    ------
    SlungSimError
        Too few rows, angles out of order, or a box symmetry that fails.
    """

    def __init__(self, yaw_deg: np.ndarray, side: np.ndarray, yaw_moment: np.ndarray,
                 drag: np.ndarray, reference_area_m2: float, reference_length_m: float,
                 source: str = "airload map") -> None:
        self.source = source
        if not (reference_area_m2 > 0.0 and math.isfinite(reference_area_m2)):
            raise SlungSimError(f"{source}: reference_area_m2={reference_area_m2!r} must be > 0")
        if not (reference_length_m > 0.0 and math.isfinite(reference_length_m)):
            raise SlungSimError(f"{source}: reference_length_m={reference_length_m!r} must "
                                f"be > 0")
        self.reference_area_m2 = float(reference_area_m2)
        self.reference_length_m = float(reference_length_m)
        angles = np.asarray(yaw_deg, dtype=float)
        if angles.size < 8:
            raise SlungSimError(f"{source}: {angles.size} rows; a map needs at least 8 over "
                                f"the full turn")
        steps = np.diff(angles)
        if np.any(steps <= 0.0):
            bad = int(np.flatnonzero(steps <= 0.0)[0])
            raise SlungSimError(f"{source}: yaw_deg must increase strictly; row {bad + 2} "
                                f"({float(angles[bad + 1]):g}) follows {float(angles[bad]):g}")
        if angles[-1] - angles[0] >= 360.0:
            raise SlungSimError(
                f"{source}: yaw_deg spans {float(angles[-1] - angles[0]):g} deg; give "
                                f"one turn (less than 360 deg, the spline closes it)")
        largest_gap = max(float(np.max(steps)), 360.0 - (angles[-1] - angles[0]))
        if largest_gap > 45.0:
            raise SlungSimError(f"{source}: a {largest_gap:g} deg gap in yaw_deg; the map must "
                                f"cover the full turn with gaps of at most 45 deg")
        radians = np.radians(angles)
        self.yaw_deg = angles
        self._columns = {name: np.asarray(column, dtype=float) for name, column in
                         (("C_Y", side), ("C_N", yaw_moment), ("C_D", drag))}
        self._splines = {name: _PeriodicSpline(radians, column)
                         for name, column in self._columns.items()}
        self._check_symmetries()

    def _check_symmetries(self) -> None:
        """C_Y and C_N odd in yaw, C_D even; all of period 180 deg (the box's symmetries)."""
        for name, column in self._columns.items():
            spline = self._splines[name]
            scale = float(np.ptp(column)) + 1e-12
            parity = 1.0 if name == "C_D" else -1.0
            for angle, value in zip(self.yaw_deg, column):
                mirrored = float(np.real(spline(math.radians(-angle))))
                if abs(mirrored - parity * value) > SYMMETRY_TOLERANCE * scale:
                    kind = "even" if parity > 0 else "odd"
                    raise SlungSimError(
                        f"{self.source}: {name}({-angle:g} deg) = {mirrored:.6g} but "
                        f"{'' if parity > 0 else '-'}{name}({angle:g} deg) = "
                        f"{parity * value:.6g}: a box's {name} must be {kind} in yaw "
                        f"(tolerance {SYMMETRY_TOLERANCE:g} of its range)")
                turned = float(np.real(spline(math.radians(angle + 180.0))))
                if abs(turned - value) > SYMMETRY_TOLERANCE * scale:
                    raise SlungSimError(
                        f"{self.source}: {name}({angle + 180.0:g} deg) = {turned:.6g} but "
                        f"{name}({angle:g} deg) = {value:.6g}: a box looks the same turned "
                        f"by 180 deg, so {name} must repeat every 180 deg "
                        f"(tolerance {SYMMETRY_TOLERANCE:g} of its range)")

    def spline_table(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(breaks [rad], shape (k + 1,); cubic coefficients, shape (4, k)) of column
        ``name`` (C_Y, C_N or C_D), highest power first, the first break the table's start:
        what a compiled loop needs to evaluate the spline exactly as :meth:`coefficients`."""
        spline = self._splines[name]
        return spline.breaks, spline.coefficients

    def coefficients(self, sideslip_rad: complex) -> AirloadCoefficients:
        """C_Y, C_N, C_D at the effective sideslip (periodic; complex allowed)."""
        return AirloadCoefficients(self._splines["C_Y"](sideslip_rad),
                                   self._splines["C_N"](sideslip_rad),
                                   self._splines["C_D"](sideslip_rad))


def _metadata_value(source: str, key: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SlungSimError(f"{source}: {key}={text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise SlungSimError(f"{source}: {key}={text.strip()!r} must be finite")
    return value


def load_airload_map(path: str | Path) -> AirloadMap:
    """Read and validate a map CSV (format in docs/physics.md, "Airload maps").

    Raises
    ------
    SlungSimError
        Missing file, missing metadata, wrong header, a non-numeric or non-finite cell,
        or a failed symmetry; the message names the file, the row and the value.
    """
    path = Path(path)
    source = f"airload map {path}"
    try:
        lines = path.read_text().splitlines()
    except OSError as error:
        raise SlungSimError(f"{source}: cannot read it ({error.strerror or error})") from None
    metadata: dict[str, float] = {}
    body: list[tuple[int, str]] = []
    for number, line in enumerate(lines, start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            key, separator, value = stripped[1:].partition(":")
            if separator and key.strip() in MAP_METADATA_KEYS:
                metadata[key.strip()] = _metadata_value(source, key.strip(), value)
            continue
        body.append((number, line))
    missing = [key for key in MAP_METADATA_KEYS if key not in metadata]
    if missing:
        raise SlungSimError(f"{source}: missing metadata line(s) "
                            f"{', '.join(f'# {key}: <value>' for key in missing)}")
    if not body:
        raise SlungSimError(f"{source}: no header row {','.join(MAP_COLUMNS)}")
    rows = list(csv.reader([line for _, line in body]))
    header = tuple(cell.strip() for cell in rows[0])
    if header != MAP_COLUMNS:
        raise SlungSimError(f"{source}: line {body[0][0]}: header {','.join(header)!r}, "
                            f"expected {','.join(MAP_COLUMNS)!r}")
    table = []
    for (number, _), row in zip(body[1:], rows[1:]):
        if len(row) != len(MAP_COLUMNS):
            raise SlungSimError(f"{source}: line {number}: {len(row)} values, expected "
                                f"{len(MAP_COLUMNS)} ({','.join(MAP_COLUMNS)})")
        values: list[float] = []
        for name, cell in zip(MAP_COLUMNS, row):
            try:
                number_value = float(cell)
            except ValueError:
                raise SlungSimError(f"{source}: line {number}: {name}={cell.strip()!r} is not "
                                    f"a number") from None
            if not math.isfinite(number_value):
                raise SlungSimError(f"{source}: line {number}: {name}={cell.strip()!r} must be "
                                    f"finite")
            values.append(number_value)
        table.append(values)
    if not table:
        raise SlungSimError(f"{source}: no data rows after the header")
    data = np.array(table)
    return AirloadMap(data[:, 0], data[:, 1], data[:, 2], data[:, 3],
                      metadata["reference_area_m2"], metadata["reference_length_m"],
                      source=source)


def format_airload_map(yaw_deg: np.ndarray, side: np.ndarray, yaw_moment: np.ndarray,
                       drag: np.ndarray, reference_area_m2: float, reference_length_m: float,
                       comment: str = "") -> str:
    """The CSV text of a map (what :func:`load_airload_map` reads)."""
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [f"# reference_area_m2: {float(reference_area_m2)!r}",
              f"# reference_length_m: {float(reference_length_m)!r}", ",".join(MAP_COLUMNS)]
    lines += [",".join(repr(float(value)) for value in row)
              for row in zip(yaw_deg, side, yaw_moment, drag)]
    return "\n".join(lines) + "\n"
