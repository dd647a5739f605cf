"""metrics.json's formation and path errors recomputed from the recording (fleet_analysis.judge),
next to the supervisor's own figures, and whether the two agree.

    scenario_beside(bag_dir, out_dir) -> the run's scenario mapping, or None
    judge_inputs(scenario) -> JudgeInputs (h, vehicle slot order, offsets, path)
    judge_series(data, inputs) -> JudgeSeries (hand points from /<v>/odom, both error series)
    judge_metrics(data, scenario) -> (metrics, notes)

Two comparisons with /fleet/status (``judge_agreement``), at every status sample whose active
vehicles all have odometry at that stamp:
- ``formation_error`` / ``path_error``: the judge's figure at the supervisor's own path parameter
  xi (status ``xi``) against the reported one: the same definition from the same positions, so
  they must agree to rounding. A wrong error norm, barycenter, frame or path point in the
  supervisor shows up here.
- ``path_error_bound``: the reported path error can never be below the distance from the
  barycenter to the path (found by minimization, no xi involved).
A sample disagrees beyond ATOL_M + RTOL * |value|. In real-time mode the supervisor may
update with a vehicle's previous state when its odometry is late (its status then carries the
new stamp), so up to ALLOWED_FRACTION of the samples may disagree before ``agree`` is false.

The headline ``formation_error_final_m`` / ``path_error_final_m`` are the judge's at the
barycenter's closest path point (no supervisor state at all), at the final sample.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Tuple

import numpy as np

from . import judge

ATOL_M = 1e-6
RTOL = 1e-6
ALLOWED_FRACTION = 0.01
#: Stamps closer than this are the same sample [s].
STAMP_ATOL_S = 1e-6
#: The final sample: the last one with as many vehicles as any sample of the last this-many s.
FINAL_WINDOW_S = 1.0
SCENARIO_FILE = 'scenario.yaml'


def scenario_beside(bag_dir, out_dir=None) -> Optional[dict]:
    """The scenario a run folder keeps next to its bag (out_dir first), as a plain mapping."""
    import yaml
    for folder in ([Path(out_dir)] if out_dir is not None else []) + [Path(bag_dir).resolve().parent]:
        path = folder / SCENARIO_FILE
        if path.is_file():
            try:
                data = yaml.safe_load(path.read_text())
            except (OSError, yaml.YAMLError):
                continue
            if isinstance(data, dict):
                return data
    return None


@dataclasses.dataclass(frozen=True)
class JudgeInputs:
    hand_length_m: float
    names: List[str]              # slot order (the scenario's vehicles)
    offsets_path: np.ndarray      # (n, 3)
    curve: judge.Curve


def judge_inputs(scenario: Mapping) -> JudgeInputs:
    """From a scenario mapping (raw YAML or validated data); ValueError naming the field."""
    from fleet_scenario import formation, scenario as scn
    vehicles = scenario.get('vehicles') or {}
    h = float(vehicles.get('hand_length_m', scn.SCHEMA['vehicles']['hand_length_m'].default))
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f'vehicles.hand_length_m must be > 0 (got {h!r})')
    offsets = formation.slots_of(scenario.get('formation'), vehicles.get('count'))
    if offsets.ndim != 2 or offsets.shape[1] != 3 or not np.all(np.isfinite(offsets)):
        raise ValueError('formation.offsets_path must be n finite 3-vectors')
    names = vehicles.get('names') or scn.default_vehicle_names(len(offsets))
    if len(names) != len(offsets):
        raise ValueError(f'vehicles.names: {len(names)} names for {len(offsets)} formation slots')
    if 'path' not in scenario:
        raise ValueError('path: missing')
    return JudgeInputs(h, [str(n) for n in names], offsets, judge.path_curve(scenario['path']))


@dataclasses.dataclass
class JudgeSeries:
    t: np.ndarray                  # (T,) every odometry stamp of any vehicle
    hand_ned: np.ndarray           # (T, n, 3), NaN where a vehicle has no odometry at t
    path: judge.PathErrorSeries    # closest point of the barycenter
    formation_error_m: np.ndarray  # (T,) at the closest point's path frame

    @property
    def present(self) -> np.ndarray:
        return np.all(np.isfinite(self.hand_ned), axis=-1)


def _at_stamps(t_ref, t, values):
    """values (sampled at t) at the stamps t_ref where t has that exact stamp, else NaN."""
    out = np.full((len(t_ref),) + values.shape[1:], np.nan)
    if not len(t):
        return out
    k = np.clip(np.searchsorted(t, t_ref - STAMP_ATOL_S), 0, len(t) - 1)
    hit = np.abs(t[k] - t_ref) <= STAMP_ATOL_S
    out[hit] = values[k[hit]]
    return out


@dataclasses.dataclass
class _Odometry:
    """What judge_series reads of a MissionData: ``vehicle`` (e.g. the estimates instead of the truth)."""
    vehicle: Mapping


def judge_series(data, inputs: JudgeInputs) -> Optional[JudgeSeries]:
    """Hand points of every vehicle from its odometry on the union of stamps; None if none."""
    odom = [data.vehicle[n] for n in inputs.names if n in data.vehicle and len(data.vehicle[n].t)]
    if not odom:
        return None
    t = np.unique(np.concatenate([v.t for v in odom]))
    hand = np.full((len(t), len(inputs.names), 3), np.nan)
    for i, name in enumerate(inputs.names):
        v = data.vehicle.get(name)
        if v is None or not len(v.t):
            continue
        q_wxyz = np.roll(v.quaternion, 1, axis=1)       # the bag's x, y, z, w -> w, x, y, z
        hand[:, i] = _at_stamps(t, v.t, judge.hand_points_ned(v.position, q_wxyz, inputs.hand_length_m))
    path = judge.path_error_series(hand, inputs.curve)
    formation = judge.formation_error_series(hand, inputs.curve, inputs.offsets_path, s=path.s)
    return JudgeSeries(t, hand, path, formation)


def final_index(series: JudgeSeries) -> int:
    """The last sample with as many vehicles as any sample of the last FINAL_WINDOW_S (a vehicle
    missing from only the very last messages does not change the final figure)."""
    count = series.present.sum(axis=1)
    late = series.t >= series.t[-1] - FINAL_WINDOW_S
    return int(np.flatnonzero(late & (count == count[late].max()))[-1])


def _num(x) -> Optional[float]:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def _compare(name: str, t, judged, reported, bound: bool = False) -> dict:
    """Per-sample agreement of the judge's figure with the supervisor's (``bound``: reported
    must only not be below judged)."""
    tol = ATOL_M + RTOL * np.maximum(np.abs(judged), np.abs(reported))
    diff = judged - reported
    bad = (diff > tol) if bound else (np.abs(diff) > tol)
    worst = int(np.argmax(diff if bound else np.abs(diff))) if len(diff) else None
    allowed = math.floor(ALLOWED_FRACTION * len(diff))
    return {'samples': int(len(diff)), 'disagreeing': int(bad.sum()), 'allowed': allowed,
            'agree': bool(len(diff)) and int(bad.sum()) <= allowed,
            'max_abs_diff_m': _num(np.max(np.abs(diff))) if len(diff) else None,
            'worst_time_s': _num(t[worst]) if worst is not None else None,
            'first_disagreeing_time_s': _num(t[np.flatnonzero(bad)[0]]) if bad.any() else None,
            'what': name}


def agreement(series: JudgeSeries, status, inputs: JudgeInputs) -> dict:
    """judge_agreement: the judge at the supervisor's xi against /fleet/status (module doc)."""
    status_names = list(status.vehicle_names) or inputs.names
    order = [status_names.index(n) if n in status_names else -1 for n in inputs.names]
    stale = getattr(status, 'stale_mask', None)
    active = np.ones((len(status.t), len(inputs.names)), dtype=bool)
    if stale is not None:
        for i, k in enumerate(order):
            if k >= 0:
                active[:, i] = ~stale[:, k]
    hand = _at_stamps(status.t, series.t, series.hand_ned)
    present = np.all(np.isfinite(hand), axis=-1)
    usable = ~np.any(active & ~present, axis=1) & (active.sum(axis=1) >= 1)
    t, hand, active = status.t[usable], hand[usable], active[usable]
    xi = status.xi[usable]
    p_b = judge.barycenters(hand, active)
    formation = judge.formation_error_series(hand, inputs.curve, inputs.offsets_path, s=xi, active=active)
    two = active.sum(axis=1) >= 2
    checks = {
        'formation_error': _compare('formation error at the supervisor xi vs status formation_error_m',
                                    t[two], formation[two], status.formation_error_m[usable][two]),
        'path_error': _compare('path error at the supervisor xi vs status path_error_m', t,
                               judge.path_error_at(inputs.curve, p_b, xi), status.path_error_m[usable]),
        'path_error_bound': _compare('distance to the path (minimized) <= status path_error_m', t,
                                     judge.closest_points(inputs.curve, p_b).distance_m,
                                     status.path_error_m[usable], bound=True),
    }
    mismatches = [k for k, c in checks.items() if c['samples'] and not c['agree']]
    compared = int(usable.sum())
    return {'agree': (not mismatches) if compared else None, 'mismatches': mismatches,
            'status_samples': int(len(status.t)), 'status_samples_compared': compared,
            'tolerance': {'abs_m': ATOL_M, 'rel': RTOL, 'allowed_fraction': ALLOWED_FRACTION},
            **checks}


def _judge_summary(series: JudgeSeries, inputs: JudgeInputs, settle_s: float) -> dict:
    k = final_index(series)
    late = series.t >= series.t[0] + settle_s

    def peak(x):
        x = x[late & np.isfinite(x)]
        return _num(np.max(x)) if len(x) else None

    return {
        'source': 'hand points from /<v>/ground_truth/odom (a bag without it: /<v>/odom) and h, path and slots '
                  'from the scenario (fleet_analysis.judge)',
        'hand_length_m': inputs.hand_length_m, 'samples': int(len(series.t)),
        'final_time_s': _num(series.t[k]), 'final_vehicles': int(series.present[k].sum()),
        'formation_error_final_m': _num(series.formation_error_m[k]),
        'path_error_final_m': _num(series.path.distance_m[k]),
        f'formation_error_max_after_{settle_s:g}s_m': peak(series.formation_error_m),
        f'path_error_max_after_{settle_s:g}s_m': peak(series.path.distance_m),
    }


def judge_metrics(data, scenario: Optional[Mapping], settle_s: float,
                  estimate: Optional[Mapping] = None) -> Tuple[Dict, List[str]]:
    """The metrics.json keys of the judge (None where it cannot tell) and notes saying why.

    ``data.vehicle``: the odometry the mission is judged on (the ground truth when the bag has it);
    ``estimate``: {vehicle: VehicleData} of what the vehicles believed (odom), None when that is
    ``data.vehicle`` itself. The *_final_estimate_m errors are the judge's on the estimates, and
    judge_agreement compares the supervisor with them (it computed from the estimates)."""
    st = data.status if data.status is not None and len(data.status) else None
    m = {'formation_error_final_supervisor_m': _num(st.formation_error_m[-1]) if st else None,
         'path_error_final_supervisor_m': _num(st.path_error_m[-1]) if st else None,
         'formation_error_final_m': None, 'path_error_final_m': None,
         'formation_error_final_estimate_m': None, 'path_error_final_estimate_m': None,
         'judge': None, 'judge_agreement': None}
    if scenario is None:
        return m, ['no scenario next to the bag: formation/path errors not recomputed '
                   '(formation_error_final_m, path_error_final_m are None; the supervisor\'s own '
                   'figures are in *_supervisor_m)']
    try:
        inputs = judge_inputs(scenario)
    except ValueError as err:
        return m, [f'scenario unusable for the judge ({err}): formation/path errors not recomputed']
    series = judge_series(data, inputs)
    if series is None:
        return m, ['no odometry of the scenario\'s vehicles: formation/path errors not recomputed']
    m['judge'] = _judge_summary(series, inputs, settle_s)
    m['formation_error_final_m'] = m['judge']['formation_error_final_m']
    m['path_error_final_m'] = m['judge']['path_error_final_m']
    seen = series if estimate is None else judge_series(_Odometry(estimate), inputs)
    if seen is not None:
        seen_summary = _judge_summary(seen, inputs, settle_s)
        m['formation_error_final_estimate_m'] = seen_summary['formation_error_final_m']
        m['path_error_final_estimate_m'] = seen_summary['path_error_final_m']
    notes = []
    if st is not None and seen is not None:
        m['judge_agreement'] = agreement(seen, st, inputs)
        if m['judge_agreement']['agree'] is False:
            notes.append('the supervisor\'s own errors disagree with the recomputed ones: '
                         + ', '.join(m['judge_agreement']['mismatches']))
    return m, notes
