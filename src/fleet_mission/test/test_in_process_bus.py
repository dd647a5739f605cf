"""The in-process bus without ROS: publish order, priorities, QoS depth, rounds, echoes and removed routes."""
import pytest

from fleet_mission.in_process_bus import ECHO_MEMORY, InProcessBus, Route


def recording_route(log, name, depth=None, priority=0):
    return Route(lambda data: log.append((name, data)), depth, priority)


def test_messages_are_delivered_in_publish_order_across_routes():
    log, bus = [], InProcessBus()
    a, b = recording_route(log, 'a'), recording_route(log, 'b')
    bus.add('/x', a), bus.add('/x', b), bus.add('/y', a)
    bus.send(bus.routes('/x'), b'1', echoed=False)
    bus.send(bus.routes('/y'), b'2', echoed=False)
    bus.send(bus.routes('/x'), b'3', echoed=False)
    assert bus.deliver() is False
    assert log == [('a', b'1'), ('b', b'1'), ('a', b'2'), ('a', b'3'), ('b', b'3')]
    assert bus.delivered == 5 and bus.pending == 0


def test_the_most_urgent_priority_is_served_first_and_each_priority_in_publish_order():
    # A real-time state in the container: odometry to the recorder (2), the supervisor (1) and the
    # controller (0), then water velocity to the recorder and the controller.
    log, bus = [], InProcessBus()
    recorder, supervisor = recording_route(log, 'recorder', priority=2), recording_route(log, 'supervisor', priority=1)
    controller = recording_route(log, 'controller', priority=0)
    for route in (recorder, supervisor, controller):
        bus.add('/auv0/odom', route)
    bus.add('/auv0/water_velocity', recorder), bus.add('/auv0/water_velocity', controller)
    bus.send(bus.routes('/auv0/odom'), b'odom', echoed=False)
    bus.send(bus.routes('/auv0/water_velocity'), b'water', echoed=False)
    assert bus.pending == 5 and bus.deliver() is False
    assert log == [('controller', b'odom'), ('controller', b'water'), ('supervisor', b'odom'),
                   ('recorder', b'odom'), ('recorder', b'water')]


def test_an_answer_sent_during_a_round_goes_before_older_less_urgent_messages_within_the_round_count():
    log, bus = [], InProcessBus()
    simulator = bus.add('/auv0/wrench_cmd', recording_route(log, 'simulator'))
    recorder = recording_route(log, 'recorder', priority=2)

    def controller(data):
        log.append(('controller', data))
        bus.send([simulator], b'wrench', echoed=False)
    bus.add('/auv0/odom', Route(controller, None)), bus.add('/auv0/odom', recorder)
    bus.send(bus.routes('/auv0/odom'), b'odom', echoed=False)
    assert bus.deliver() is True                   # two waited at the call: two delivered, one left
    assert log == [('controller', b'odom'), ('simulator', b'wrench')]
    assert bus.deliver() is False and log[-1] == ('recorder', b'odom')


@pytest.mark.parametrize('priority', [-1, 3, 10])
def test_a_priority_the_bus_does_not_have_is_refused(priority):
    with pytest.raises(ValueError, match='priority must be in 0..2'):
        Route(lambda data: None, None, priority)


def test_the_first_message_on_an_empty_bus_wakes_the_executor_once():
    wakes = []
    bus = InProcessBus(wake=lambda: wakes.append(1))
    route = bus.add('/x', Route(lambda data: None, None))
    bus.send([route], b'1', echoed=False)
    bus.send([route], b'2', echoed=False)
    assert wakes == [1]
    bus.deliver()
    bus.send([route], b'3', echoed=False)
    assert wakes == [1, 1]


def test_a_round_delivers_what_was_queued_before_it_and_says_more_came():
    log, bus = [], InProcessBus()
    second = bus.add('/second', recording_route(log, 'second'))

    def forward(data):
        log.append(('first', data))
        bus.send([second], data + b'!', echoed=False)
    first = bus.add('/first', Route(forward, None))
    bus.send([first], b'm', echoed=False)
    assert bus.deliver() is True            # the forwarded message waits for the next round
    assert log == [('first', b'm')]
    assert bus.deliver() is False
    assert log == [('first', b'm'), ('second', b'm!')]


@pytest.mark.parametrize('depth, sent, received', [
    (1, [b'1', b'2', b'3'], [b'3']),
    (2, [b'1', b'2', b'3'], [b'2', b'3']),
    (None, [b'1', b'2', b'3'], [b'1', b'2', b'3']),   # keep all
    (5, [b'1'], [b'1']),
])
def test_a_route_keeps_at_most_its_depth_like_a_keep_last_queue(depth, sent, received):
    log, bus = [], InProcessBus()
    route = bus.add('/x', recording_route(log, 'r', depth))
    for data in sent:
        bus.send([route], data, echoed=False)
    bus.deliver()
    assert [data for _, data in log] == received


def test_the_dds_copy_of_an_echoed_message_is_dropped_and_anything_else_delivered():
    log, bus = [], InProcessBus()
    route = bus.add('/x', recording_route(log, 'r'))
    bus.send([route], b'ours', echoed=True)
    bus.deliver()
    route.from_dds(b'ours')          # the copy DDS brings back: already delivered
    route.from_dds(b'theirs')        # from another process: delivered
    route.from_dds(b'ours')          # a second identical message is news: only one echo was due
    assert log == [('r', b'ours'), ('r', b'theirs'), ('r', b'ours')]
    assert route.echoes_dropped == 1


def test_a_message_not_sent_over_dds_expects_no_echo():
    log, bus = [], InProcessBus()
    route = bus.add('/x', recording_route(log, 'r'))
    bus.send([route], b'm', echoed=False)
    bus.deliver()
    route.from_dds(b'm')
    assert log == [('r', b'm'), ('r', b'm')] and route.echoes_dropped == 0


def test_echoes_that_never_come_are_forgotten_after_echo_memory():
    route = Route(lambda data: None, None)
    bus = InProcessBus()
    for i in range(ECHO_MEMORY + 5):
        bus.send([route], str(i).encode(), echoed=True)
    assert len(route.echoes) == ECHO_MEMORY and b'0' not in route.echoes


def test_a_removed_route_gets_nothing_more_not_even_what_was_queued():
    log, bus = [], InProcessBus()
    kept, removed = bus.add('/x', recording_route(log, 'kept')), bus.add('/x', recording_route(log, 'removed'))
    bus.send(bus.routes('/x'), b'1', echoed=False)
    bus.remove('/x', removed)
    bus.send(bus.routes('/x'), b'2', echoed=False)
    bus.deliver()
    assert log == [('kept', b'1'), ('kept', b'2')]
    assert list(bus.routes('/x')) == [kept] and list(bus.routes('/unknown')) == []
    bus.remove('/x', removed)        # twice: nothing happens


def test_a_failing_callback_leaves_the_rest_of_the_round_queued():
    log, bus = [], InProcessBus()

    def fail(data):
        raise RuntimeError('callback failed')
    bus.add('/x', Route(fail, None))
    bus.add('/x', recording_route(log, 'after'))
    bus.send(bus.routes('/x'), b'1', echoed=False)
    with pytest.raises(RuntimeError, match='callback failed'):
        bus.deliver()
    assert bus.pending == 1
    assert bus.deliver() is False and log == [('after', b'1')]
