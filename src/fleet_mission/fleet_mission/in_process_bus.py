"""In-process delivery between the nodes of one container: the queues, without ROS.

What rclcpp's intra-process communication does for C++ components, for the suite's Python nodes
in ``fleet_container``: a message that one node of the process publishes to a raw subscription of
another is handed over as the same bytes, instead of going through Fast DDS's history and
listener and being taken again by the executor (about 15 us per publish or take on a 2-core
machine: a third of a 200-vehicle step's CPU). Each subscription keeps its own queue with its QoS depth,
and gets its messages in the order they were published. Between subscriptions, a *priority*
(the node's, set by the container) comes first: what the loop waits on (controllers, simulator)
before what only reads along (the supervisor in real time, whose update comes later anyway; the
recorder), so that in real time a controller's answer is not queued behind the recorder's and the
supervisor's handling of the same state. Within a priority, publish order. Messages are delivered
a round at a time, so the executor's other events (timers, DDS messages from other processes) run
between two rounds.

When a publish also went out over DDS (a reader outside the bus exists: another process, or a
typed subscription in the container), that DDS copy also reaches the bus's own subscriptions; it
is recognised by its bytes and dropped (an *echo*). Anything else that arrives over DDS, such
as a message from ``ros2 topic pub`` in another process, is delivered as usual.
"""
from __future__ import annotations

from collections import deque
from typing import Callable, Deque, Dict, List, Optional, Sequence, Tuple

#: Priorities, most urgent first: the loop's nodes, the supervisor, the recorder (``container.DELIVERY_PRIORITY``).
PRIORITIES = 3

#: Copies sent over DDS whose echo a route still expects: the echo is taken a few executor events
#: later, so this only bounds what echoes that never come (a full DDS queue) can leave behind.
ECHO_MEMORY = 64


class Route:
    """One subscription served in process: its callback and its queue (the subscription's depth)."""

    __slots__ = ('callback', 'inbox', 'echoes', 'echoes_dropped', 'priority')

    def __init__(self, callback: Callable[[bytes], None], depth: Optional[int], priority: int = 0):
        if not 0 <= priority < PRIORITIES:
            raise ValueError(f'priority must be in 0..{PRIORITIES - 1}, got {priority}')
        self.priority = priority
        self.callback = callback
        self.inbox: Deque[bytes] = deque(maxlen=depth)   # None: keep all
        self.echoes: Deque[bytes] = deque(maxlen=ECHO_MEMORY)
        self.echoes_dropped = 0

    def from_dds(self, data: bytes) -> None:
        """A DDS delivery to this subscription: the echo of a bus message (dropped) or news."""
        if self.echoes and data in self.echoes:
            self.echoes.remove(data)
            self.echoes_dropped += 1
            return
        self.callback(data)


class InProcessBus:
    """The routes of one process by topic, and the messages waiting for delivery: one queue per
    priority, each in publish order.

    ``wake`` is called when a message arrives at an empty bus: it must make the executor call
    ``deliver`` soon (the container resets a zero-period timer)."""

    def __init__(self, wake: Callable[[], None] = lambda: None):
        self._routes: Dict[str, List[Route]] = {}
        self._queues: Tuple[Deque[Route], ...] = tuple(deque() for _ in range(PRIORITIES))
        self.wake = wake
        self.delivered = 0

    def add(self, topic: str, route: Route) -> Route:
        self._routes.setdefault(topic, []).append(route)
        return route

    def remove(self, topic: str, route: Route) -> None:
        """Stop serving ``route``; what it had not received yet is dropped with it."""
        routes = self._routes.get(topic, [])
        if route in routes:
            routes.remove(route)
        route.inbox.clear()

    def routes(self, topic: str) -> Sequence[Route]:
        return self._routes.get(topic, ())

    def summary(self) -> str:
        """One line for the container's log: what the bus carried."""
        routes = [route for topic_routes in self._routes.values() for route in topic_routes]
        echoes = sum(route.echoes_dropped for route in routes)
        return (f'in-process delivery: {self.delivered} messages handed over to {len(routes)} '
                f'subscriptions on {sum(1 for r in self._routes.values() if r)} topics; {echoes} DDS '
                'copies of them (sent for readers outside the process) dropped')

    @property
    def pending(self) -> int:
        return sum(map(len, self._queues))

    def send(self, routes: Sequence[Route], data: bytes, echoed: bool) -> None:
        """Queue ``data`` for every route; ``echoed``: it also went out over DDS (expect a copy)."""
        if not any(self._queues):
            self.wake()
        queues = self._queues
        for route in routes:
            route.inbox.append(data)
            queues[route.priority].append(route)
            if echoed:
                route.echoes.append(data)

    def deliver(self) -> bool:
        """One round: as many messages as were waiting at the call, each time the oldest of the most
        urgent priority that has one (a message sent during the round can come before older, less
        urgent ones). True if some are left (the next round delivers them)."""
        for _ in range(self.pending):
            route = self._next_route()
            if route.inbox:          # empty when its depth dropped the message, or it was removed
                self.delivered += 1
                route.callback(route.inbox.popleft())
        return any(self._queues)

    def _next_route(self) -> Route:
        for queue in self._queues:
            if queue:
                return queue.popleft()
        raise RuntimeError('no message waits')    # deliver() asks only for as many as wait
