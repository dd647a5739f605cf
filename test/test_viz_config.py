"""The shipped Foxglove layout and RViz config, checked without a viewer: every panel is placed,
every topic is one a mission records, every message path names a field of that topic's type."""
import json
import re

import pytest
import yaml

from harness import REPO

LAYOUT = REPO / 'config' / 'foxglove' / 'fleet_layout.json'
RVIZ = REPO / 'config' / 'rviz' / 'fleet.rviz'
VEHICLES = ['auv0', 'auv1', 'auv2', 'auv3', 'auv4']      # the default names


@pytest.fixture(scope='module')
def topics():
    from fleet_analysis.topics import mission_topics as vehicle_topics
    from fleet_mission.recorder import vehicle_topics as recorder_topics
    names = vehicle_topics(VEHICLES)
    table = recorder_topics(VEHICLES)
    assert set(names) == set(table)              # what a mission records has a known type each
    return table


def panel_ids(node):
    if isinstance(node, str):
        return [node]
    return panel_ids(node['first']) + panel_ids(node['second'])


def field_type(typestore, msgtype, path):
    """The type at ``a.b.c`` of msgtype, or KeyError naming the missing field."""
    for name in path.split('.'):
        fields = dict(typestore.fielddefs[msgtype][1])
        if name not in fields:
            raise KeyError(f'{msgtype} has no field {name}')
        kind, detail = fields[name]
        msgtype = detail if isinstance(detail, str) else (detail[0] if isinstance(detail[0], str) else None)
    return msgtype


def test_layout_places_every_panel_on_recorded_topics_and_fields(topics):
    from fleet_mission.recorder import build_typestore
    layout = json.loads(LAYOUT.read_text())
    config = layout['configById']
    placed = panel_ids(layout['layout'])
    assert sorted(placed) == sorted(config) and len(set(placed)) == len(placed)
    assert {pid.split('!')[0] for pid in placed} == {'3D', 'Plot', 'StateTransitions', 'DiagnosticSummary'}
    typestore = build_typestore()
    paths = [s['value'] for pid, c in config.items() for s in c.get('paths', [])]
    assert len(paths) == 8
    for value in paths:
        topic, field = re.fullmatch(r'(/[\w/]+)\.([\w.]+)', value).groups()
        assert topic in topics, value
        field_type(typestore, topics[topic], field)       # raises if the field does not exist
    scene = config['3D!fleet']
    assert set(scene['topics']) <= set(topics)
    assert scene['followTf'] == 'map' and scene['layers']['grid']['frameId'] == 'map'
    urdf = [layer for layer in scene['layers'].values() if layer['layerId'] == 'foxglove.Urdf']
    assert [(u['topic'], u['framePrefix']) for u in urdf] == [('/robot_description', f'{v}/') for v in VEHICLES]
    assert config['DiagnosticSummary!diagnostics']['topicToRender'] in topics


def test_rviz_config_views_the_map_with_recorded_topics(topics):
    rviz = yaml.safe_load(RVIZ.read_text())['Visualization Manager']
    assert rviz['Global Options']['Fixed Frame'] == 'map'
    displays = rviz['Displays']
    used = [d['Topic']['Value'] for d in displays if 'Topic' in d]
    used += [d['Description Topic']['Value'] for d in displays if 'Description Topic' in d]
    assert used and set(used) <= set(topics)
    prefixes = [d['TF Prefix'] for d in displays if d['Class'] == 'rviz_default_plugins/RobotModel']
    assert prefixes == VEHICLES
    latched = {d['Topic']['Value']: d['Topic']['Durability Policy'] for d in displays if 'Topic' in d}
    assert latched['/fleet/path'] == 'Transient Local' and latched['/fleet/markers'] == 'Volatile'
