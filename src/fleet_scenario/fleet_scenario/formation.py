"""Formation slots generated from a pattern, for fleets too large to list by hand. ROS-free.

A scenario gives either the slots p_f,i themselves (``formation.offsets_path``) or a pattern
(``formation.pattern``) these functions expand. The slots are in the formation (path) frame:
x along the track, y across it (to the right), z down; they sum to zero, as the formation task
(24)-(25) requires of them, and neighbouring slots are ``spacing_m`` apart.

    pattern_slots('grid', n=200, spacing_m=15.0, columns=20) -> (200, 3)
    hand_offsets_at_heading(slots, heading_deg) -> (n, 3) the slots turned to a start heading, NED
    min_pair_distance(points) -> the smallest distance between two of them
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

#: line_abreast: one row across the track; grid: rows across the track, one behind the other.
PATTERN_TYPES = ('line_abreast', 'grid')


def default_columns(n: int) -> int:
    """Slots per row of a grid when the scenario does not say: as square as n allows."""
    return max(1, int(math.ceil(math.sqrt(n))))


def pattern_slots(kind: str, n: int, spacing_m: float, columns: Optional[int] = None) -> np.ndarray:
    """(n, 3) slots of a pattern, summing to zero.

    line_abreast: n slots on the cross-track axis. grid: rows of ``columns`` slots across the
    track (default ``default_columns(n)``), the rows ``spacing_m`` apart along it, the first one
    in front; a last row that is not full is centred too. Any two slots are at least
    ``spacing_m`` apart (same row: along y; different rows: along x)."""
    if kind not in PATTERN_TYPES:
        raise ValueError(f'pattern type {kind!r} is not one of {list(PATTERN_TYPES)}')
    if n < 1:
        raise ValueError(f'a pattern needs at least one vehicle (got n = {n})')
    if not (math.isfinite(spacing_m) and spacing_m > 0.0):
        raise ValueError(f'spacing_m must be a finite number > 0 (got {spacing_m!r})')
    per_row = n if kind == 'line_abreast' else (default_columns(n) if columns is None else int(columns))
    if per_row < 1:
        raise ValueError(f'columns must be >= 1 (got {per_row})')
    index = np.arange(n)
    row, column = index // per_row, index % per_row
    in_row = np.minimum(per_row, n - row * per_row)         # slots in each slot's row
    slots = np.zeros((n, 3))
    slots[:, 0] = -row * spacing_m
    slots[:, 1] = (column - (in_row - 1) / 2.0) * spacing_m
    slots -= slots.mean(axis=0)
    slots[np.abs(slots) < 1e-9 * spacing_m] = 0.0      # exact zeros where symmetry gives them
    return slots


def hand_offsets_at_heading(slots_path, heading_deg: float) -> np.ndarray:
    """The slots turned about the vertical to a heading, in NED: where the hand points start when
    the formation frame is level and points along the vehicles' initial heading."""
    yaw = math.radians(heading_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(slots_path, dtype=float) @ rz.T


def min_pair_distance(points) -> float:
    """The smallest distance between two of the points (inf for fewer than two)."""
    p = np.asarray(points, dtype=float)
    if len(p) < 2:
        return math.inf
    ii, jj = np.triu_indices(len(p), 1)
    diff = p[ii] - p[jj]
    return float(np.sqrt(np.min(np.einsum('ij,ij->i', diff, diff))))


def slots_of(formation_section, count) -> np.ndarray:
    """(n, 3) slots of a scenario's ``formation`` section as written (not validated): its
    ``offsets_path``, or its ``pattern`` expanded for ``count`` vehicles. ValueError naming the field."""
    section = formation_section if isinstance(formation_section, dict) else {}
    pattern = section.get('pattern')
    if section.get('offsets_path') is None and isinstance(pattern, dict):
        try:
            return pattern_slots(pattern['type'], int(count), float(pattern['spacing_m']), pattern.get('columns'))
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(f'formation.pattern: cannot expand it for vehicles.count = {count!r} ({err})') from None
    try:
        return np.asarray(section['offsets_path'], dtype=float)
    except (KeyError, TypeError, ValueError):
        raise ValueError('formation.offsets_path: missing or not a list of 3-vectors') from None
