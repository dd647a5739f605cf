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


def look_up(w, graph):
    """One check as watch_publishers runs it, on a graph {topic: [publisher names]}: the topics looked up."""
    due = w.due(lambda topic: len(graph.get(topic, [])))
    for topic in due:
        w.update(topic, graph.get(topic, []))
    return due


def test_a_small_watch_looks_up_every_topic_at_every_check():
    w = fleet_watch(src.LOOKUPS_PER_CHECK)
    assert w.due(lambda topic: 1 / 0) == list(w.expected)       # no count needed either


def test_a_large_watch_looks_up_its_topics_in_turn_and_a_changed_count_at_once():
    n = 3 * src.LOOKUPS_PER_CHECK + 5
    w = fleet_watch(n)
    graph = {topic: list(names) for topic, names in w.expected.items()}
    seen = []
    for _ in range(4):                                          # every topic within ceil(n / lookups) checks
        due = look_up(w, graph)
        assert len(due) <= src.LOOKUPS_PER_CHECK + n            # (the first check: every count is new)
        seen += due
    assert set(seen) == set(w.expected)
    assert all(len(look_up(w, graph)) == src.LOOKUPS_PER_CHECK for _ in range(5))     # settled: only in turn
    # a new publisher changes the count: looked up (and reported) at the next check, in turn or not
    rogue_topic = '/auv7/wrench_cmd'
    graph[rogue_topic] = graph[rogue_topic] + ['/rogue']
    due = look_up(w, graph)
    assert rogue_topic in due and w.present == {rogue_topic: ('/rogue',)}
    assert all(rogue_topic in look_up(w, graph) for _ in range(3))   # while it is there
    # a publisher replaced by another between two checks (same count): seen when its turn comes
    swapped = '/auv30/wrench_cmd'
    graph[swapped] = ['/impostor']
    found = [swapped in look_up(w, graph) and w.present.get(swapped) == ('/impostor',) for _ in range(4)]
    assert any(found)
