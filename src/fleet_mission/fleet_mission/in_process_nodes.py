"""The rclpy side of in-process delivery (``in_process_bus``): node classes whose publishers and
raw subscriptions use the container's bus.

``in_process_class(NodeClass, bus)`` is the node class itself with a mixin in front: the same
constructor, parameters, names and DDS endpoints (``ros2 topic info`` counts the same publishers
and subscribers), so the graph and the bag cannot tell it from the plain class. Only the way a
message travels between two nodes of the process changes.

Which subscriptions the bus serves: raw ones (bytes in, as the suite's nodes and the recorder take
their streams) that are volatile. A transient-local subscription stays on DDS, which keeps the
last message for it; a typed one (e.g. rclpy's own ``/clock`` time source) too. The bus has no
lock: the nodes publish from the executor's thread, as every node of the suite does.
"""
from __future__ import annotations

import time
from typing import Any, Dict, Tuple

from rclpy.clock import Clock, ClockType
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile
from rclpy.serialization import serialize_message

from .in_process_bus import InProcessBus, Route


#: How long a publisher trusts its count of matched readers [s]: asking rmw costs a few
#: microseconds, and with 0.1 s a 200-vehicle step (~0.1 s of wall) asked it for every publish
#: (3.5 % of the container's CPU). A reader matched since gets the messages at most this late.
READER_COUNT_TTL_S = 1.0


class InProcessPublisher(Publisher):
    """A publisher that hands its messages to the bus's routes of its topic, and sends them over
    DDS only when a reader outside the bus is matched (or it is transient local, for late readers)."""

    def attach(self, bus: InProcessBus) -> None:
        self._bus = bus
        self._resolved_topic = self.topic_name
        self._always_dds = self.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        self._readers, self._readers_until = 0, float('-inf')

    def publish(self, msg) -> None:
        routes = self._bus.routes(self._resolved_topic)
        if not routes:
            return super().publish(msg)
        if isinstance(msg, bytes):
            data = msg
        elif isinstance(msg, self.msg_type):
            data = serialize_message(msg)   # the bytes DDS would carry; sent over DDS as they are
        else:
            raise TypeError(f'Expected {self.msg_type}, got {type(msg)}')
        outside = self._always_dds or self._matched_readers() > len(routes)
        self._bus.send(routes, data, echoed=outside)
        if outside:
            super().publish(data)

    def _matched_readers(self) -> int:
        now = time.monotonic()
        if now >= self._readers_until:
            self._readers, self._readers_until = self.get_subscription_count(), now + READER_COUNT_TTL_S
        return self._readers


def _depth(qos: QoSProfile):
    return None if qos.history == HistoryPolicy.KEEP_ALL else max(1, qos.depth)


class InProcessNode:
    """Mixin in front of a node class (``in_process_class``); ``in_process_bus`` is set there."""

    in_process_bus: InProcessBus
    in_process_priority: int = 0

    def __init__(self, *args, **kwargs):
        self._in_process_routes: Dict[Any, Tuple[str, Route]] = {}   # subscription -> (topic, route)
        super().__init__(*args, **kwargs)

    def create_publisher(self, msg_type, topic, qos_profile, **kwargs) -> Publisher:
        kwargs.setdefault('publisher_class', InProcessPublisher)
        publisher = super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        if isinstance(publisher, InProcessPublisher):
            publisher.attach(self.in_process_bus)
        return publisher

    def create_subscription(self, msg_type, topic, callback, qos_profile, *, raw: bool = False, **kwargs):
        qos = qos_profile if isinstance(qos_profile, QoSProfile) else QoSProfile(depth=qos_profile)
        if not raw or qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
            return super().create_subscription(msg_type, topic, callback, qos_profile, raw=raw, **kwargs)
        route = Route(callback, _depth(qos), self.in_process_priority)
        subscription = super().create_subscription(msg_type, topic, route.from_dds, qos_profile,
                                                   raw=True, **kwargs)
        self.in_process_bus.add(subscription.topic_name, route)
        self._in_process_routes[subscription] = (subscription.topic_name, route)
        return subscription

    def destroy_subscription(self, subscription) -> bool:
        served = self._in_process_routes.pop(subscription, None)
        if served is not None:
            self.in_process_bus.remove(*served)
        return super().destroy_subscription(subscription)


def in_process_class(node_class: type, bus: InProcessBus, priority: int = 0) -> type:
    """``node_class`` with the mixin in front, its endpoints on ``bus``, its subscriptions served
    with ``priority`` (0 first; ``in_process_bus``)."""
    return type(node_class.__name__, (InProcessNode, node_class),
                {'in_process_bus': bus, 'in_process_priority': priority, '__module__': node_class.__module__})


def start_delivery(bus: InProcessBus, node) -> Any:
    """Deliver the bus's messages from ``node``'s executor: a zero-period timer on the steady clock,
    running while messages wait and cancelled when the bus is empty. Returns the timer."""
    def deliver_round():
        if not bus.deliver():
            timer.cancel()

    timer = node.create_timer(0.0, deliver_round, clock=Clock(clock_type=ClockType.STEADY_TIME),
                              autostart=False)
    bus.wake = timer.reset
    if bus.pending:
        timer.reset()
    return timer
