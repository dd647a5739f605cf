"""The messaging floor of a lockstep step: the mission's graph in one process, with nodes that
only pass messages on (what the single layout would cost if the nodes computed nothing).

    python -m fleet_bench.bench_tools.lockstep_floor --vehicles 3 --steps 2000 --out floor.json

The same topics, message types, QoS and raw (serialized) publish and take as the mission nodes, on
the executor they spin on (fleet_common.spin.make_executor), one 0.1 s step at a time:

- ``fleet_sim`` publishes /clock, /tf and each vehicle's odom, ground_truth/odom and water_velocity;
  it starts the next step once every vehicle's wrench_cmd of this one is in;
- ``nsb_supervisor`` takes odom and water_velocity; with every vehicle's odom in, it publishes each
  hand_accel_cmd and /fleet/status (and /fleet/markers every other step, at 5 Hz);
- each ``<vehicle>/hand_position_controller`` takes odom, water_velocity and hand_accel_cmd; with
  odom and mu in, it publishes wrench_cmd and hand_state;
- ``fleet_recorder`` takes every one of those streams (the 'all' profile) and publishes
  /fleet_recorder/progress once a step is complete, which the simulator takes.

The messages are pre-serialized default messages (a TFMessage with one transform per vehicle), so
no time goes to encoding, decoding, physics, the NSB or writing a bag. Prints and writes (--out) the
wall and CPU time per step and the messages published and taken per step.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Dict, List

STEP_S = 0.1
#: The per-vehicle streams, as (suffix, message type name), that a step carries.
VEHICLE_STREAMS = (('odom', 'Odometry'), ('ground_truth/odom', 'Odometry'), ('water_velocity', 'TwistStamped'),
                   ('hand_accel_cmd', 'AccelStamped'), ('wrench_cmd', 'WrenchStamped'), ('hand_state', 'HandState'))


def _message_classes() -> Dict[str, type]:
    from fleet_msgs.msg import FleetStatus, HandState
    from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from tf2_msgs.msg import TFMessage
    from visualization_msgs.msg import MarkerArray
    return {cls.__name__: cls for cls in (FleetStatus, HandState, AccelStamped, TwistStamped, WrenchStamped,
                                          Odometry, Clock, TFMessage, MarkerArray)}


def _payloads(classes: Dict[str, type], vehicles: int) -> Dict[str, bytes]:
    """One serialized message per type; /tf holds a transform per vehicle, as the simulator's."""
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import serialize_message
    data = {name: serialize_message(cls()) for name, cls in classes.items()}
    data['TFMessage'] = serialize_message(classes['TFMessage'](transforms=[TransformStamped()] * vehicles))
    return data


class Graph:
    """What every floor node shares: the message classes, one payload per type, the counts of
    publications and takes (the figures per step are their sums over the measured steps)."""

    def __init__(self, vehicles: List[str]):
        self.vehicles = vehicles
        self.classes = _message_classes()
        self.payload = _payloads(self.classes, len(vehicles))
        self.published = 0
        self.taken = 0

    def publish(self, publisher, kind: str) -> None:
        publisher.publish(self.payload[kind])
        self.published += 1

    def taker(self, then=None):
        """A raw subscription callback that counts the take, then calls ``then()`` if given."""
        def take(_data):
            self.taken += 1
            if then is not None:
                then()
        return take

    def every(self, count: int, then):
        """A callback that calls ``then()`` at every ``count``-th call (one step of n vehicles)."""
        seen = {'count': 0}

        def tick():
            seen['count'] += 1
            if seen['count'] == count:
                seen['count'] = 0
                then()
        return tick


def _build(graph: Graph, on_step_done):
    """(nodes, start): the five kinds of node, wired as the mission's; start() publishes step 0."""
    sim, publish_step = _simulator(graph, on_step_done)
    controllers = [_controller(graph, name) for name in graph.vehicles]
    return [sim, _supervisor(graph), *controllers, _recorder(graph)], publish_step


def _simulator(graph: Graph, on_step_done):
    """(node, publish_step): the states of a step out; the next step once every wrench is in."""
    from fleet_common.qos import COMMAND_QOS, PROGRESS_QOS, STATE_PUB_QOS, TF_QOS
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    node, kinds = Node('fleet_sim'), graph.classes
    clock_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)        # as the simulator's
    publishers = [(node.create_publisher(kinds['Clock'], '/clock', clock_qos), 'Clock'),
                  (node.create_publisher(kinds['TFMessage'], '/tf', TF_QOS), 'TFMessage')]
    for name in graph.vehicles:
        for suffix, kind in VEHICLE_STREAMS[:3]:
            publishers.append((node.create_publisher(kinds[kind], f'/{name}/{suffix}', STATE_PUB_QOS), kind))

    def publish_step():
        for publisher, kind in publishers:
            graph.publish(publisher, kind)

    step_done = graph.every(len(graph.vehicles), lambda: on_step_done() and publish_step())
    for name in graph.vehicles:
        node.create_subscription(kinds['WrenchStamped'], f'/{name}/wrench_cmd', graph.taker(step_done),
                                 COMMAND_QOS, raw=True)
    node.create_subscription(kinds['Clock'], '/fleet_recorder/progress', graph.taker(), PROGRESS_QOS, raw=True)
    return node, publish_step


def _supervisor(graph: Graph):
    """With every vehicle's odom of a step in: each mu, the status, the markers every other step."""
    from fleet_common.qos import COMMAND_PUB_QOS, PUBLISHER_DEPTH, STATE_QOS, STATUS_PUB_QOS
    from rclpy.node import Node
    node, kinds = Node('nsb_supervisor'), graph.classes
    mu_pubs = [node.create_publisher(kinds['AccelStamped'], f'/{name}/hand_accel_cmd', COMMAND_PUB_QOS)
               for name in graph.vehicles]
    status_pub = node.create_publisher(kinds['FleetStatus'], '/fleet/status', STATUS_PUB_QOS)
    markers_pub = node.create_publisher(kinds['MarkerArray'], '/fleet/markers', PUBLISHER_DEPTH)
    steps = {'count': 0}

    def update():
        for publisher in mu_pubs:
            graph.publish(publisher, 'AccelStamped')
        graph.publish(status_pub, 'FleetStatus')
        steps['count'] += 1
        if steps['count'] % 2 == 0:
            graph.publish(markers_pub, 'MarkerArray')

    on_odom = graph.taker(graph.every(len(graph.vehicles), update))
    for name in graph.vehicles:
        node.create_subscription(kinds['Odometry'], f'/{name}/odom', on_odom, STATE_QOS, raw=True)
        node.create_subscription(kinds['TwistStamped'], f'/{name}/water_velocity', graph.taker(), STATE_QOS,
                                 raw=True)
    return node


def _controller(graph: Graph, name: str):
    """Answers a step once its odom and its mu are both in (in either order)."""
    from fleet_common.qos import COMMAND_PUB_QOS, COMMAND_QOS, STATE_PUB_QOS, STATE_QOS
    from rclpy.node import Node
    node, kinds = Node('hand_position_controller', namespace=f'/{name}'), graph.classes
    wrench_pub = node.create_publisher(kinds['WrenchStamped'], 'wrench_cmd', COMMAND_PUB_QOS)
    hand_pub = node.create_publisher(kinds['HandState'], 'hand_state', STATE_PUB_QOS)
    seen = {'odom': 0, 'mu': 0}

    def on(kind):
        def arrived():
            seen[kind] += 1
            if seen['odom'] == seen['mu']:
                graph.publish(wrench_pub, 'WrenchStamped')
                graph.publish(hand_pub, 'HandState')
        return graph.taker(arrived)

    node.create_subscription(kinds['Odometry'], 'odom', on('odom'), STATE_QOS, raw=True)
    node.create_subscription(kinds['TwistStamped'], 'water_velocity', graph.taker(), STATE_QOS, raw=True)
    node.create_subscription(kinds['AccelStamped'], 'hand_accel_cmd', on('mu'), COMMAND_QOS, raw=True)
    return node


def _recorder(graph: Graph):
    """Takes every stream; says a step is complete once it holds each vehicle's hand_state of it."""
    from fleet_common.qos import PROGRESS_QOS, STATE_QOS, TF_QOS
    from rclpy.node import Node
    node, kinds = Node('fleet_recorder'), graph.classes
    progress_pub = node.create_publisher(kinds['Clock'], '/fleet_recorder/progress', PROGRESS_QOS)
    step_complete = graph.taker(graph.every(len(graph.vehicles), lambda: graph.publish(progress_pub, 'Clock')))
    topics = [('/clock', 'Clock', STATE_QOS), ('/tf', 'TFMessage', TF_QOS), ('/fleet/status', 'FleetStatus', STATE_QOS),
              ('/fleet/markers', 'MarkerArray', STATE_QOS)]
    topics += [(f'/{name}/{suffix}', kind, STATE_QOS) for name in graph.vehicles for suffix, kind in VEHICLE_STREAMS]
    for topic, kind, profile in topics:
        callback = step_complete if topic.endswith('/hand_state') else graph.taker()
        node.create_subscription(kinds[kind], topic, callback, profile, raw=True)
    return node


def time_limit_s(vehicles: int, steps: int) -> float:
    """Wall time a run may take before it counts as hung: a minute for start-up and matching, then
    2 ms per vehicle and step (about ten times the 0.14-0.27 ms measured on this 2-core VM)."""
    return 60.0 + 0.002 * vehicles * steps


def _wait_for_matches(nodes, executor, timeout_s: float = 60.0) -> None:
    """Every publisher matched by all its readers in the graph before the first step."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        if all(pub.get_subscription_count() >= _expected_readers(pub.topic_name)
               for node in nodes for pub in node.publishers if pub.topic_name.startswith('/')
               and not pub.topic_name.startswith(('/rosout', '/parameter_events'))):
            return
    raise RuntimeError('lockstep_floor: publishers did not match their readers in time')


def _expected_readers(topic: str) -> int:
    """Readers per topic in the floor graph: the recorder on everything, plus the nodes that act on it."""
    if topic.endswith(('/odom', '/water_velocity')) and 'ground_truth' not in topic:
        return 3                 # supervisor, controller, recorder
    if topic.endswith(('/hand_accel_cmd', '/wrench_cmd')):
        return 2                 # its consumer and the recorder
    return 1


def run(vehicle_count: int, steps: int, warmup: int) -> dict:
    import rclpy
    from fleet_common.spin import make_executor
    rclpy.init()
    graph = Graph([f'auv{i}' for i in range(vehicle_count)])
    progress = {'step': 0, 'marks': {}}

    def on_step_done() -> bool:
        progress['step'] += 1
        if progress['step'] in (warmup, warmup + steps):
            progress['marks'][progress['step']] = (time.perf_counter(), time.process_time(), graph.published,
                                                   graph.taken)
        return progress['step'] < warmup + steps

    nodes, start = _build(graph, on_step_done)
    executor = make_executor()
    for node in nodes:
        executor.add_node(node)
    try:
        _wait_for_matches(nodes, executor)
        start()
        deadline = time.monotonic() + time_limit_s(vehicle_count, warmup + steps)
        while progress['step'] < warmup + steps and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    if warmup + steps not in progress['marks']:
        raise RuntimeError(f'lockstep_floor: only {progress["step"]} of {warmup + steps} steps completed')
    (w0, c0, p0, t0), (w1, c1, p1, t1) = progress['marks'][warmup], progress['marks'][warmup + steps]
    step_ms = 1e3 * (w1 - w0) / steps
    return {'vehicles': vehicle_count, 'steps': steps, 'step_ms': step_ms, 'cpu_ms_per_step': 1e3 * (c1 - c0) / steps,
            'rtf': 1e3 * STEP_S / step_ms, 'published_per_step': (p1 - p0) / steps, 'taken_per_step': (t1 - t0) / steps}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='lockstep_floor', description=__doc__.split('\n\n')[0])
    parser.add_argument('--vehicles', type=int, default=3)
    parser.add_argument('--steps', type=int, default=2000, help='measured steps')
    parser.add_argument('--warmup', type=int, default=100, help='steps before measuring')
    parser.add_argument('--out', help='JSON result file')
    args = parser.parse_args(argv)
    result = run(args.vehicles, args.steps, args.warmup)
    print(json.dumps(result))
    if args.out:
        with open(args.out, 'w') as out:
            json.dump(result, out)
    return 0


if __name__ == '__main__':
    sys.exit(main())
