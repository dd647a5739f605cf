"""The expected-publisher watch (ROS-free): what is reported, when, and what a recording keeps."""
from fleet_common import sources as src

ODOM, MU = '/auv0/odom', '/auv0/hand_accel_cmd'


def watch():
    return src.SourceWatch({ODOM: [src.SIMULATOR_NODE], MU: [src.SUPERVISOR_NODE]})


def test_expected_publishers_and_none_at_all_are_ok():
    w = watch()
    assert w.update(ODOM, []) == [] and w.update(ODOM, ['/fleet_sim']) == []
    assert w.update(MU, ['/nsb_supervisor']) == []
    assert not w.alarm
    assert w.status()[:2] == ('OK', 'ok')


def test_a_foreign_publisher_is_reported_once_and_kept_after_it_left():
    w = watch()
    assert w.update(MU, ['/nsb_supervisor', '/rogue']) == ['/rogue']
    level, message, values = w.status()
    assert level == 'ERROR' and '/rogue on /auv0/hand_accel_cmd' in message
    assert dict(values)[src.UNEXPECTED_KEY + MU] == '/rogue'
    assert w.update(MU, ['/nsb_supervisor', '/rogue']) == []          # not new: no second report
    assert w.update(MU, ['/nsb_supervisor']) == []
    level, _, values = w.status()
    assert level == 'WARN' and dict(values)[src.UNEXPECTED_KEY + MU] == '/rogue'
    assert w.update(MU, ['/rogue', '/other']) == ['/other']
    assert dict(w.status()[2])[src.UNEXPECTED_KEY + MU] == '/other,/rogue'


def test_a_name_expected_on_one_topic_is_foreign_on_another():
    w = watch()
    assert w.update(ODOM, ['/nsb_supervisor']) == ['/nsb_supervisor']
    assert w.update(MU, ['/nsb_supervisor']) == []


def test_vehicle_placeholder_and_node_names():
    assert src.for_vehicle([src.CONTROLLER_NODE, '/fixed'], 'auv3') == ['/auv3/hand_position_controller', '/fixed']
    assert src.node_fqn('fleet_sim', '/') == '/fleet_sim'
    assert src.node_fqn('hand_position_controller', '/auv1') == '/auv1/hand_position_controller'


def test_the_recording_tells_every_foreign_publisher_by_topic():
    diagnostic_values = {
        ('fleet_sim: sources', 'fleet_sim'): {'publisher checks': '4'},
        ('nsb_supervisor: sources', 'fleet'): {src.UNEXPECTED_KEY + '/auv2/odom': '/spoofer'},
        ('hand_position_controller: auv2 sources', 'auv2'): {src.UNEXPECTED_KEY + '/auv2/odom': '/spoofer,/b'},
    }
    assert src.unexpected_in(diagnostic_values) == {'/auv2/odom': ['/b', '/spoofer']}
    assert src.unexpected_in({}) == {}


def test_a_publisher_without_a_node_name_counts_only_when_it_stays_unnamed():
    """The graph learns a ROS node's endpoints before its name: unnamed for a moment is no alarm."""
    unnamed = src.node_fqn('_NODE_NAME_UNKNOWN_', '_NODE_NAMESPACE_UNKNOWN_')
    assert unnamed == src.UNNAMED
    w = watch()
    assert w.update(ODOM, [unnamed]) == [] and not w.alarm
    assert w.update(ODOM, ['/fleet_sim']) == []                  # its name arrived
    for _ in range(src.UNNAMED_GRACE_CHECKS - 1):
        assert w.update(ODOM, ['/fleet_sim', unnamed]) == []
    assert w.update(ODOM, ['/fleet_sim', unnamed]) == [src.UNNAMED] and w.alarm   # a participant with no node


def fleet_watch(n):
    return src.SourceWatch({f'/auv{k}/wrench_cmd': [f'/auv{k}/hand_position_controller'] for k in range(n)})


def look_up(w, graph, matched=None):
    """One check as watch_publishers runs it, on a graph {topic: [publisher names]}: the topics
    looked up (``matched``: {topic: matched count}, default: the graph's count)."""
    due = w.due()
    for topic in due:
        names = graph.get(topic, [])
        w.update(topic, names, (matched or {}).get(topic, len(names)))
    return due


def test_every_topic_is_looked_up_at_the_first_check_then_only_when_its_publishers_change():
    w = fleet_watch(50)
    graph = {topic: list(names) for topic, names in w.expected.items()}
    assert look_up(w, graph) == list(w.expected)
    assert look_up(w, graph) == [] and look_up(w, graph) == []       # settled: no look-up at all
    rogue_topic = '/auv7/wrench_cmd'
    graph[rogue_topic] = graph[rogue_topic] + ['/rogue']
    w.mark(rogue_topic)                                             # its subscription matched one more
    assert look_up(w, graph) == [rogue_topic] and w.present == {rogue_topic: ('/rogue',)}
    assert all(look_up(w, graph) == [rogue_topic] for _ in range(3))   # while it is there
    graph[rogue_topic] = graph[rogue_topic][:1]
    assert look_up(w, graph) == [rogue_topic] and not w.alarm
    assert look_up(w, graph) == []                                  # gone: settled again
    w.mark('/not/watched')
    assert look_up(w, graph) == []


def test_a_publisher_replaced_by_another_between_two_checks_is_seen_at_the_next():
    """Two matched events (one left, one came) with the same count: looked up all the same."""
    w = fleet_watch(3)
    graph = {topic: list(names) for topic, names in w.expected.items()}
    look_up(w, graph)
    graph['/auv1/wrench_cmd'] = ['/impostor']
    w.mark('/auv1/wrench_cmd')
    w.mark('/auv1/wrench_cmd')
    assert look_up(w, graph) == ['/auv1/wrench_cmd'] and w.present == {'/auv1/wrench_cmd': ('/impostor',)}


def test_a_topic_stays_due_while_the_graph_names_fewer_publishers_than_matched():
    """The match can come before the graph knows the publisher: looked up again until it does."""
    w = fleet_watch(1)
    topic = '/auv0/wrench_cmd'
    graph = {topic: ['/auv0/hand_position_controller']}
    look_up(w, graph)
    w.mark(topic)
    assert look_up(w, graph, matched={topic: 2}) == [topic] and not w.alarm     # not in the graph yet
    graph[topic] = graph[topic] + ['/rogue']
    assert look_up(w, graph, matched={topic: 2}) == [topic] and w.present == {topic: ('/rogue',)}
    graph[topic] = graph[topic][:1]
    assert look_up(w, graph, matched={topic: 1}) == [topic]
    assert look_up(w, graph, matched={topic: 1}) == []
