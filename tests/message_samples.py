"""Deterministic, non-default samples of every project message, and exact comparison.

Used by the cross-process round-trip test: the sender process and the test build the
same sample from the same seed, so each side knows what the other must see.
"""
from __future__ import annotations

import array
import hashlib
import importlib
import math
from typing import Any

import numpy as np

#: Every message of slung_interfaces, by name.
PROJECT_MESSAGES = ('LoadState', 'WallForce', 'TrackedAngle', 'DragEstimate',
                    'DivergenceStatus', 'FreestreamSpeed')

_FLOAT_SPECIALS = (float('nan'), float('inf'), -float('inf'), -0.0, 5e-324, 1.7976931348623157e308)


def message_class(name: str) -> type:
    return getattr(importlib.import_module('slung_interfaces.msg'), name)


def _unit(seed: str) -> int:
    return int.from_bytes(hashlib.sha256(seed.encode()).digest()[:8], 'little')


def _value(field_type: str, seed: str) -> Any:
    h = _unit(seed)
    base = field_type.split('<')[0]
    if base.startswith('sequence') or field_type.endswith(']'):
        raise AssertionError('sequences are handled by the caller')
    if base in ('double', 'float'):
        if h % 4 == 0:
            return _FLOAT_SPECIALS[h % len(_FLOAT_SPECIALS)] if base == 'double' else float('nan')
        value = (h % 2_000_001 - 1_000_000) / 997.0
        return float(np.float32(value)) if base == 'float' else value
    if base == 'boolean':
        return bool(h % 2)
    if base.startswith('uint') or base == 'octet':
        bits = int(base[4:]) if base.startswith('uint') else 8
        return h % (1 << bits)
    if base.startswith('int'):
        bits = int(base[3:])
        return h % (1 << bits) - (1 << (bits - 1))
    if base == 'string':
        return f'value-{h % 100000}-θ'
    raise AssertionError(f'no sample rule for {field_type}')


def sample_message(cls: type, seed: str = 'seed') -> Any:
    """Fill every field of ``cls`` with a value derived from ``seed`` and the field name."""
    msg = cls()
    for field, field_type in cls.get_fields_and_field_types().items():
        key = f'{seed}/{field}'
        if field_type.startswith('sequence<'):
            inner = field_type[len('sequence<'):-1]
            values = [_value(inner, f'{key}/{i}') for i in range(3 + _unit(key) % 4)]
            setattr(msg, field, values)
        elif '/' in field_type:
            pkg, name = field_type.split('/')
            sub = getattr(importlib.import_module(f'{pkg}.msg'), name)
            setattr(msg, field, sample_message(sub, key))
        else:
            setattr(msg, field, _value(field_type, key))
    return msg


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or (
            a == b and math.copysign(1, a) == math.copysign(1, b))
    return a == b


def message_differences(expected: Any, actual: Any, prefix: str = '') -> list[str]:
    """List the fields in which ``actual`` differs from ``expected`` (NaN equals NaN)."""
    diffs = []
    for field in expected.get_fields_and_field_types():
        a, b = getattr(expected, field), getattr(actual, field)
        path = f'{prefix}{field}'
        if hasattr(a, 'get_fields_and_field_types'):
            diffs += message_differences(a, b, path + '.')
        elif isinstance(a, (list, tuple, array.array, np.ndarray)):
            a_list, b_list = list(a), list(b)
            if len(a_list) != len(b_list) or not all(
                    _same(float(x), float(y)) if isinstance(x, float) else x == y
                    for x, y in zip(a_list, b_list)):
                diffs.append(f'{path}: sent {a_list!r}, got {b_list!r}')
        elif not _same(a, b):
            diffs.append(f'{path}: sent {a!r}, got {b!r}')
    return diffs


#: DivergenceStatus' margin-trend fields and its contract-version-2 fields (its last
#: ones) as a swing monitor without a tunnel speed and without a pitch fills them, "not
#: estimated": for the tests that build a verdict field by field (rosbags needs every
#: field).
NO_MARGIN_TREND: dict[str, Any] = {
    'tunnel_speed_m_s': math.nan, 'predicted_divergence_speed_m_s': math.nan,
    'predicted_divergence_speed_low_m_s': math.nan,
    'predicted_divergence_speed_high_m_s': math.nan, 'margin_at_tunnel_speed': math.nan,
    'margin_warning': 0.2, 'speeds_identified': 0,
    'trend_speeds_m_s': np.zeros(0), 'trend_values': np.zeros(0),
    'contract_version': 2, 'conical_state': 0, 'mean_angle_rad': math.nan,
    'conical_amplitude_rad': math.nan, 'conical_growth_rate_per_s': math.nan}

#: WallForce's contract-version-3 fields (its last ones) as a wall_aero with pitch
#: locked fills them: for the tests that build a WallForce field by field.
PITCH_LOCKED_WALL_FORCE: dict[str, Any] = {
    'vertical_force_n': math.nan, 'drag_force_n': math.nan, 'pitch_moment_n_m': math.nan}
