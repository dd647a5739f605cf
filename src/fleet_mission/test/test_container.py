"""The fleet_container manifest: what it accepts, and the field it names when it refuses (ROS-free)."""
import pytest
import yaml

from fleet_mission.container import NODE_KINDS, ManifestError, read_manifest, write_manifest

GOOD = [{'kind': 'nsb_supervisor', 'ros_args': ['--params-file', 'sup.yaml']},
        {'kind': 'hand_position_controller', 'namespace': 'auv0', 'ros_args': []},
        {'kind': 'fleet_sim'}]


def test_a_written_manifest_reads_back_as_written(tmp_path):
    path = write_manifest(tmp_path / 'm.yaml', GOOD, recorder=['--out', 'bag', '--topics', '/clock'])
    data = read_manifest(path)
    assert data['nodes'] == GOOD and data['recorder'] == ['--out', 'bag', '--topics', '/clock']


def test_every_kind_has_a_delivery_priority_and_the_recorder_comes_last():
    from fleet_mission.container import DELIVERY_PRIORITY, RECORDER_PRIORITY
    from fleet_mission.in_process_bus import PRIORITIES
    assert set(DELIVERY_PRIORITY) == set(NODE_KINDS)
    assert DELIVERY_PRIORITY['fleet_sim'] == DELIVERY_PRIORITY['hand_position_controller'] == 0
    assert max(DELIVERY_PRIORITY.values()) < RECORDER_PRIORITY == PRIORITIES - 1


def test_every_kind_names_a_node_class_of_the_suite():
    import importlib
    for module, cls in NODE_KINDS.values():
        assert hasattr(importlib.import_module(module), cls), (module, cls)


@pytest.mark.parametrize('document, words', [
    ('', 'nodes: a non-empty list'),
    ('nodes: []', 'nodes: a non-empty list'),
    ('nodes: [{kind: fleet_sim}]\nlaunch: 1', "unknown key(s) ['launch']"),
    ('nodes: [{kind: planner}]', "nodes[0].kind: 'planner' is not one of"),
    ('nodes: [{kind: fleet_sim}, 3]', 'nodes[1]: a mapping'),
    ('nodes: [{kind: fleet_sim, name: x}]', "nodes[0]: unknown key(s) ['name']"),
    ('nodes: [{kind: hand_position_controller, namespace: [auv0]}]', 'nodes[0].namespace: a string'),
    ('nodes: [{kind: fleet_sim, ros_args: --params-file}]', 'nodes[0].ros_args: a list of strings'),
    ('nodes: [{kind: fleet_sim}]\nrecorder: [--out, 3]', 'recorder: the recorder command line'),
    ('nodes: [{kind: fleet_sim', 'while parsing'),
])
def test_a_bad_manifest_is_refused_naming_the_field(tmp_path, document, words):
    path = tmp_path / 'm.yaml'
    path.write_text(document)
    with pytest.raises(ManifestError) as err:
        read_manifest(path)
    assert words in str(err.value) and str(path) in str(err.value)


def test_a_missing_manifest_is_refused_naming_the_file(tmp_path):
    with pytest.raises(ManifestError, match='No such file'):
        read_manifest(tmp_path / 'absent.yaml')


def test_write_manifest_refuses_what_it_could_not_read_back(tmp_path):
    with pytest.raises(ManifestError, match='kind'):
        write_manifest(tmp_path / 'm.yaml', [{'kind': 'teleop'}])
    assert yaml.safe_load((tmp_path / 'm.yaml').read_text())['nodes'] == [{'kind': 'teleop'}]


def test_the_recorder_closes_its_bag_before_the_nodes_are_destroyed():
    """Destroying 200 nodes takes longer than fleet_mission waited before SIGKILL (a bag left
    without its metadata): the recorder goes first, then the nodes, then the live view."""
    from fleet_mission.container import destroy
    order = []

    class Endpoint:
        def __init__(self, name):
            self.name = name

        def destroy_node(self):
            order.append(self.name)

        def close(self):
            order.append(self.name)

    destroy([Endpoint('fleet_sim'), Endpoint('auv0')], Endpoint('recorder'), Endpoint('live view'))
    assert order == ['recorder', 'fleet_sim', 'auv0', 'live view']
    order.clear()
    destroy([Endpoint('fleet_sim')], None, None)
    assert order == ['fleet_sim']
