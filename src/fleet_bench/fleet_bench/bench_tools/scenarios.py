"""Scenario files for the bench: variants of the paper mission and an n-vehicle formation mission."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from fleet_scenario import formation

PAPER_SCENARIO = Path('config/scenarios/paper_spiral.yaml')
NOMINAL_MODEL = Path('config/vehicles/lauv_nominal.yaml')


def repo_root() -> Path:
    """The repository (the folder holding config/scenarios/paper_spiral.yaml): cwd or above this file."""
    starts = [Path.cwd(), Path(__file__).resolve()]
    for start in starts:
        for folder in (start, *start.parents):
            if (folder / PAPER_SCENARIO).is_file():
                return folder
    raise FileNotFoundError(f'{PAPER_SCENARIO} not found above {Path.cwd()} or {Path(__file__).resolve()}; '
                            'run the bench from the repository root')


FLEET_200_SCENARIO = Path('config/scenarios/fleet_200.yaml')


def scenario_variant(source: Path, out_file: Path, duration_s: float, time_mode: str = 'lockstep',
                     record: Optional[bool] = None, root: Optional[Path] = None, layout: Optional[str] = None,
                     controllers_per_process: Optional[int] = None) -> Path:
    """A copy of a shipped scenario (relative to the repository) with another duration / time mode /
    process layout (vehicle model made absolute); 'grouped' hosts controllers_per_process
    controllers per process (default: every one in one process), another layout one each."""
    root = root or repo_root()
    src = root / source
    data = yaml.safe_load(src.read_text())
    for key in ('model', 'controller_model'):
        value = data['vehicles'].get(key)
        if value and not Path(value).is_absolute():
            data['vehicles'][key] = str((src.parent / value).resolve())
    data['mission']['duration_s'] = float(duration_s)
    data.setdefault('simulation', {})['time_mode'] = time_mode
    if record is not None:
        data['mission']['record'] = bool(record)
    if layout is not None:
        data['mission']['process_layout'] = layout
        count = int(data['vehicles']['count'])
        data['vehicles']['controllers_per_process'] = (controllers_per_process or count) if layout == 'grouped' else 1
    out_file.parent.mkdir(parents=True, exist_ok=True)
    out_file.write_text(yaml.safe_dump(data, sort_keys=False))
    return out_file


def paper_variant(out_file: Path, duration_s: float, time_mode: str = 'lockstep',
                  record: Optional[bool] = None, root: Optional[Path] = None,
                  process_layout: str = 'per_node') -> Path:
    """A copy of the paper scenario with another duration / time mode / process layout (vehicle model
    made absolute); 'grouped' hosts every controller in one process."""
    return scenario_variant(PAPER_SCENARIO, out_file, duration_s, time_mode, record, root, layout=process_layout)


def grid_offsets(n: int, spacing_m: float = 15.0) -> np.ndarray:
    """n slots of a flat grid (rows across the path, one behind the other), centred: sum zero; about
    twice as long as wide (fleet_scenario.formation, the scenarios' own pattern)."""
    return formation.pattern_slots('grid', n, spacing_m, columns=max(1, int(math.ceil(math.sqrt(n / 2.0)))))


# Older fleet_sim versions could not start without obstacles (obstacles.* typed parameters without a
# default: get_parameter() raised ParameterUninitializedException). far_obstacle=True gives the
# formation mission one small cylinder 5 km behind the start instead: the fleet moves away from it,
# so it is never inside the collision cone and obstacle avoidance stays inactive.
FAR_OBSTACLE = {'id': 'far_behind', 'position_ned': [-5000.0, 0.0, 0.0], 'radius_m': 1.0,
                'avoidance_radius_m': 2.0}


def formation_scenario(out_file: Path, n: int, duration_s: float, controllers_per_process: int = 10,
                       spacing_m: float = 15.0, root: Optional[Path] = None,
                       far_obstacle: bool = False) -> Path:
    """n vehicles in a grid formation (spacing > d_COLAV: no COLAV) on a straight path, starting in
    their slots at cruise speed; no obstacles (or only FAR_OBSTACLE)."""
    root = root or repo_root()
    offsets = grid_offsets(n, spacing_m)
    data = {
        'name': f'bench_formation_{n}',
        'description': f'bench: {n} vehicles, {spacing_m:g} m grid, straight path, no obstacles',
        'vehicles': {'count': n, 'model': str((root / NOMINAL_MODEL).resolve()), 'actuation': 'moments',
                     'hand_length_m': 1.0, 'controllers_per_process': int(controllers_per_process)},
        'initial': {'barycenter_ned': [0.0, 0.0, 20.0], 'hand_offsets_ned': offsets.tolist(),
                    'heading_deg': 0.0, 'surge_mps': 1.0},
        'environment': {'current_ned': [0.0, 0.0, 0.0], 'obstacles': [dict(FAR_OBSTACLE)] if far_obstacle else []},
        'path': {'type': 'straight', 'start': [0.0, 0.0, 20.0], 'direction': [1.0, 0.0, 0.0]},
        'formation': {'offsets_path': offsets.tolist()},
        'supervisor': {'rate_hz': 10.0, 'd_colav_m': 10.0, 'u_los_mps': 1.0, 'lookahead_m': 15.0},
        'simulation': {'time_mode': 'lockstep', 'physics_rate_hz': 100.0, 'state_rate_hz': 10.0},
        'mission': {'duration_s': float(duration_s),
                    'process_layout': 'grouped' if controllers_per_process > 1 else 'per_node'},
    }
    out_file.parent.mkdir(parents=True, exist_ok=True)
    out_file.write_text(yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    return out_file
