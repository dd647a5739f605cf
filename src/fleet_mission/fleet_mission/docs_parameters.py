"""The README's parameter tables, one per node, rendered from the nodes' parameter specs.

    python -m fleet_mission.docs_parameters [--readme README.md] [--check]

Each table sits between ``<!-- parameters:<table> begin -->`` and ``<!-- parameters:<table> end -->``
in the README; this rewrites what is between the markers. ``--check`` changes nothing and exits 1 when
a table differs from the specs (test/test_docs_parameters.py runs it).
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Dict, List

from auv_fleet_sim.parameters import SIMULATOR_PARAMETERS
from fleet_common.parameter_spec import ParameterSpec, markdown_table
from hand_position_ctrl.parameters import CONTROLLER_PARAMETERS
from fleet_comms.parameters import LINK_PARAMETERS
from nsb_controller.parameters import SUPERVISOR_PARAMETERS, TOPSIDE_PARAMETERS, path_parameter_specs

REGENERATE = 'tools/run.sh python -m fleet_mission.docs_parameters'


def table_specs() -> Dict[str, List[ParameterSpec]]:
    """Table name -> its parameters. The supervisor's path.* parameters depend on path.type: all types'."""
    path_types = next(spec.choices for spec in SUPERVISOR_PARAMETERS if spec.name == 'path.type')
    return {
        'fleet_sim': SIMULATOR_PARAMETERS,
        'hand_position_controller': CONTROLLER_PARAMETERS,
        'nsb_supervisor': SUPERVISOR_PARAMETERS,
        'nsb_supervisor.path': [spec for path_type in path_types for spec in path_parameter_specs(path_type)],
        'acoustic_link': LINK_PARAMETERS,
        'nsb_topside_supervisor': TOPSIDE_PARAMETERS,
    }


def _block(name: str) -> re.Pattern:
    marker = f'<!-- parameters:{re.escape(name)}'
    return re.compile(rf'({marker} begin -->\n)(.*?)({marker} end -->)', re.DOTALL)


def readme_tables(readme_text: str) -> Dict[str, str]:
    """Table name -> the table the README holds now (between its markers)."""
    found = {}
    for name in table_specs():
        match = _block(name).search(readme_text)
        if match is None:
            raise ValueError(f'README: no <!-- parameters:{name} begin --> ... end --> markers')
        found[name] = match[2]
    return found


def render(readme_text: str) -> str:
    """The README with every parameter table rendered from the specs."""
    readme_tables(readme_text)           # every pair of markers is there
    for name, specs in table_specs().items():
        table = markdown_table(specs)
        readme_text = _block(name).sub(lambda m: m[1] + table + m[3], readme_text, count=1)
    return readme_text


def readme_tool_parser(module: str, doc: str) -> argparse.ArgumentParser:
    """The command line of a tool that rewrites part of the README (``python -m <module> --readme FILE``)."""
    parser = argparse.ArgumentParser(prog=f'python -m {module}', description=doc.split('\n\n')[0])
    parser.add_argument('--readme', default='README.md')
    return parser


def main(argv=None) -> int:
    parser = readme_tool_parser('fleet_mission.docs_parameters', __doc__)
    parser.add_argument('--check', action='store_true', help='exit 1 if a table differs; change nothing')
    args = parser.parse_args(argv)
    readme = Path(args.readme)
    text = readme.read_text()
    wanted = render(text)
    if wanted == text:
        return 0
    if args.check:
        print(f'{readme}: parameter tables differ from the specs; regenerate: {REGENERATE}', file=sys.stderr)
        return 1
    readme.write_text(wanted)
    print(f'{readme}: parameter tables rewritten')
    return 0


if __name__ == '__main__':
    sys.exit(main())
