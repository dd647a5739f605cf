"""The nodes' parameter files of a mission, written from its scenario without running it.

These are the files ``fleet_mission run`` leaves in ``<out>/params/`` (``test/test_two_hosts.py``
checks they are byte for byte the same), for starting the nodes by hand, on one machine or on
several (README, "Running the nodes yourself" and "Across machines"):

    python -m fleet_mission.params_files SCENARIO.yaml --out DIR [--seed N]

Exit codes: 0 written; 2 invalid scenario or seed (nothing written).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Dict, Optional

from fleet_scenario import scenario as scn

#: The file of each node, named after the node.
FILE_NAMES = {'fleet_sim': 'fleet_sim.yaml', 'controller': 'hand_position_controller.yaml',
              'supervisor': 'nsb_supervisor.yaml', 'topside': 'nsb_topside_supervisor.yaml',
              'link': 'acoustic_link.yaml'}


def acoustic(scenario: scn.Scenario) -> bool:
    """Whether the mission runs over the acoustic link (acoustic_link, nsb_topside_supervisor)."""
    return scenario.data['comms']['mode'] == 'acoustic'


def write_params_files(scenario: scn.Scenario, params_dir: Path, seed: Optional[int] = None) -> Dict[str, Path]:
    """{'fleet_sim' | 'controller' | 'supervisor': file} in ``params_dir`` ('topside' and 'link' instead of
    'supervisor' over the acoustic link); ``seed`` replaces the scenario's."""
    params_dir.mkdir(parents=True, exist_ok=True)
    sim = scn.simulator_parameters(scenario)
    if seed is not None:
        sim['seed'] = seed
    parameters = {'fleet_sim': sim, 'controller': scn.controller_parameters(scenario)}
    if acoustic(scenario):
        link = scn.link_parameters(scenario)
        if seed is not None:
            link['seed'] = seed
        parameters.update(topside=scn.topside_parameters(scenario), link=link)
    else:
        parameters['supervisor'] = scn.supervisor_parameters(scenario)
    # use_sim_time false: no node of ours reads its ROS clock (message stamps drive every
    # computation, wall-clock timeouts use the steady clock); true would only add a /clock
    # subscription per node.
    return {node: scn.write_params_file(params_dir / FILE_NAMES[node], values, False)
            for node, values in parameters.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m fleet_mission.params_files',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('scenario')
    parser.add_argument('--out', required=True, help='folder for the three parameter files')
    parser.add_argument('--seed', type=int, help="seed of the mission's random draws (overrides the scenario's)")
    args = parser.parse_args(argv)
    try:
        scenario = scn.load(args.scenario)
        seed = scn.check_seed('--seed', args.seed) if args.seed is not None else None
    except scn.ScenarioError as err:
        print(f'fleet_mission.params_files: invalid scenario: {err}', file=sys.stderr)
        return 2
    for path in write_params_files(scenario, Path(args.out), seed).values():
        print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
