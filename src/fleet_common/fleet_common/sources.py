"""Who publishes on a node's inputs: every input has the publishers it expects, checked in the graph.

Without SROS2 nothing authenticates a publisher, but a node can see who publishes on its inputs:
the ROS graph names the node of every publisher (``get_publishers_info_by_topic``). Each node is
told which nodes may publish on each of its inputs (``expected_publishers.*`` parameters, written
by ``fleet_mission`` from the mission's configuration) and looks at start, then at the first check
(every ``source_check_period_s`` of wall time, steady clock) after the publishers matched to its
subscription on that input changed. A publisher from any other node is reported:
one ERROR line in the node's log per new publisher, an ERROR status ``<node>: sources`` in
/diagnostics while it is there, and its name under ``unexpected publishers <topic>`` in that
status for the rest of the run (so the recording tells even after it left; ``fleet_mission``
copies them to metrics.json ``unexpected_publishers``).

What this does not do: a node name is not an identity. A foreign node that takes the name of an
expected one is not told apart (SROS2 is the answer to that), and a foreign publisher's messages
are taken until the next check sees it (rclpy does not say which publisher sent a message).
Subscribers are never reported: the orchestrator's monitor, the recorder and ``ros2 topic echo``
only read. Nor is a publisher whose QoS the subscription cannot match: it delivers nothing (rclpy
logs it as an incompatible QoS offer).

The watch itself (``SourceWatch``) is ROS-free; ``watch_publishers`` runs it on a node.
"""
from __future__ import annotations

from typing import Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Set, Tuple

#: The suite's node names (fully qualified), as the orchestrator starts them; ``{vehicle}`` stands
#: for the vehicle's name (its namespace).
SIMULATOR_NODE = '/fleet_sim'
SUPERVISOR_NODE = '/nsb_supervisor'
CONTROLLER_NODE = '/{vehicle}/hand_position_controller'

#: Diagnostic keys: ``UNEXPECTED_KEY + topic`` -> the foreign nodes seen on that topic, comma-separated;
#: ``STRICT_TRIP_KEY`` -> why a controller went to failsafe for good (``strict_sources``).
UNEXPECTED_KEY = 'unexpected publishers '
STRICT_TRIP_KEY = 'strict_sources tripped'
DEFAULT_CHECK_PERIOD_S = 1.0
#: A publisher the graph knows no node of: a DDS participant that is not a ROS node, or a ROS node
#: whose name has not arrived yet (its endpoints are discovered first, its name a moment later).
UNNAMED = '(no ROS node name)'
#: Checks in a row that must see an unnamed publisher before it is reported (the name of a ROS node
#: usually arrives within milliseconds, but on a fresh, busy start it was still unknown two checks
#: later and tripped strict_sources on the simulator itself).
UNNAMED_GRACE_CHECKS = 5
_RMW_UNKNOWN_NAME = '_NODE_NAME_UNKNOWN_'


def for_vehicle(names: Iterable[str], vehicle: str) -> List[str]:
    """Expected node names with ``{vehicle}`` filled in."""
    return [name.replace('{vehicle}', vehicle) for name in names]


def node_fqn(name: str, namespace: str) -> str:
    """'/ns/name' of a node from the graph's name and namespace (``UNNAMED`` when the graph has none)."""
    if name == _RMW_UNKNOWN_NAME:
        return UNNAMED
    return f'{namespace.rstrip("/")}/{name}'


def describe(topic: str, nodes: Sequence[str]) -> str:
    return f'{", ".join(nodes)} on {topic}'


class SourceWatch:
    """The expected publishers of each topic, and the unexpected ones seen so far.

    ``update(topic, publishers)`` takes the node names publishing on ``topic`` now and returns the
    unexpected ones never seen there before (each is reported once). An ``UNNAMED`` publisher counts
    once it was there ``UNNAMED_GRACE_CHECKS`` checks in a row.
    """

    def __init__(self, expected: Mapping[str, Iterable[str]]):
        self.expected: Dict[str, frozenset] = {topic: frozenset(names) for topic, names in expected.items()}
        self.present: Dict[str, Tuple[str, ...]] = {}     # unexpected publishers now, per topic
        self.seen: Dict[str, Set[str]] = {}               # every unexpected publisher seen, per topic
        self.checks = 0
        self._unnamed_checks: Dict[str, int] = {}         # checks in a row with an unnamed publisher
        self._changed: Set[str] = set(self.expected)      # publishers changed since the last look-up

    def mark(self, topic: str) -> None:
        """The publishers of ``topic`` changed (one matched or left the node's subscription)."""
        if topic in self.expected:
            self._changed.add(topic)

    def due(self) -> List[str]:
        """The topics to look up at this check: those whose publishers changed since their last
        look-up, and those with an unexpected or a still unnamed publisher (all at the first)."""
        return [t for t in self.expected if t in self._changed or t in self.present or t in self._unnamed_checks]

    def update(self, topic: str, publishers: Iterable[str], matched: Optional[int] = None) -> List[str]:
        """``publishers``: the node names the graph has on ``topic`` now; ``matched``: how many
        publishers the node's subscription has matched (None: not known). The graph can learn of
        a matched publisher a moment after the match: while it names fewer, the topic stays due."""
        publishers = set(publishers)
        if matched is None or len(publishers) >= matched:
            self._changed.discard(topic)
        if UNNAMED in publishers:
            self._unnamed_checks[topic] = self._unnamed_checks.get(topic, 0) + 1
            if self._unnamed_checks[topic] < UNNAMED_GRACE_CHECKS:
                publishers.discard(UNNAMED)
        else:
            self._unnamed_checks.pop(topic, None)
        unexpected = tuple(sorted(publishers - self.expected[topic]))
        if unexpected:
            self.present[topic] = unexpected
        else:
            self.present.pop(topic, None)
        seen = self.seen.setdefault(topic, set())
        new = [name for name in unexpected if name not in seen]
        seen.update(new)
        if not seen:
            del self.seen[topic]
        return new

    @property
    def alarm(self) -> bool:
        """An unexpected publisher is there now."""
        return bool(self.present)

    def status(self) -> Tuple[str, str, List[Tuple[str, str]]]:
        """(level name 'OK' | 'WARN' | 'ERROR', message, key-values) for the node's sources status."""
        values = [('publisher checks', str(self.checks))]
        values += [(UNEXPECTED_KEY + topic, ','.join(sorted(names))) for topic, names in sorted(self.seen.items())]
        if self.present:
            now = '; '.join(describe(topic, names) for topic, names in sorted(self.present.items()))
            return 'ERROR', f'unexpected publishers: {now}', values
        if self.seen:
            return 'WARN', 'unexpected publishers seen earlier (gone now)', values
        return 'OK', 'ok', values


def unexpected_in(diagnostic_values: Mapping[object, Mapping[str, str]]) -> Dict[str, List[str]]:
    """{topic: [foreign nodes]} over every status's last key-values (what a recording tells)."""
    found: Dict[str, Set[str]] = {}
    for values in diagnostic_values.values():
        for key, value in values.items():
            if key.startswith(UNEXPECTED_KEY) and value:
                found.setdefault(key[len(UNEXPECTED_KEY):], set()).update(v for v in value.split(',') if v)
    return {topic: sorted(names) for topic, names in sorted(found.items())}


def watch_publishers(node, watch: SourceWatch, period_s: float,
                     on_new: Callable[[str, List[str]], None]):
    """Check ``watch``'s topics on ``node``'s graph now and every ``period_s`` of wall time (steady
    clock: the check must run while sim time stands still); ``on_new(topic, nodes)`` for each new
    unexpected publisher. Returns the timer.

    A graph look-up walks the whole graph (~0.4 ms per topic with 200 vehicles in the graph, so
    looking up every input every second cost a 200-vehicle process a third of its CPU). The node's
    own subscription on a topic says when its publishers change: its "matched" event fires for
    every publisher that matches or leaves, so a topic is looked up only then (and while it has an
    unexpected or an unnamed publisher). A topic the node does not subscribe to is looked up at
    every check."""
    from rclpy.clock import Clock, ClockType
    subscriptions = {sub.topic_name: sub for sub in node.subscriptions if sub.topic_name in watch.expected}
    for topic, sub in subscriptions.items():
        _on_publishers_changed(node, sub, lambda _info, topic=topic: watch.mark(topic))
    unsubscribed = [topic for topic in watch.expected if topic not in subscriptions]

    def check():
        watch.checks += 1
        for topic in unsubscribed:
            watch.mark(topic)
        for topic in watch.due():
            try:
                publishers = [node_fqn(info.node_name, info.node_namespace)
                              for info in node.get_publishers_info_by_topic(topic)]
                matched = subscriptions[topic].get_publisher_count() if topic in subscriptions else None
            except Exception:   # noqa: BLE001 - the timer fired while the process shuts down
                if node.context.ok():
                    raise
                return
            new = watch.update(topic, publishers, matched)
            if new:
                on_new(topic, new)

    check()
    return node.create_timer(period_s, check, clock=Clock(clock_type=ClockType.STEADY_TIME))


def _on_publishers_changed(node, subscription, callback) -> None:
    """``callback(info)`` on ``subscription``'s matched event, attached after its creation the way
    ``create_subscription`` attaches its own event handlers (destroyed with the subscription)."""
    from rclpy.event_handler import EventHandler, QoSSubscriptionEventType
    handler = EventHandler(callback_group=subscription.callback_group, callback=callback,
                           event_type=QoSSubscriptionEventType.RCL_SUBSCRIPTION_MATCHED,
                           parent_impl=subscription.handle)
    subscription.event_handlers.append(handler)
    node.add_waitable(handler)
