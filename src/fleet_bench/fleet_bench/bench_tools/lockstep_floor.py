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


class Counter:
    """Publications and takes of the whole graph (the figure per step is their sum over steps)."""

    def __init__(self):
        self.published = 0
        self.taken = 0


def _publish(publisher, payload: bytes, counter: Counter) -> None:
    publisher.publish(payload)
    counter.published += 1


def _build(vehicles: List[str], counter: Counter, on_step_done):
    """(nodes, start): the five kinds of node, wired as the mission's; start() publishes step 0."""
    from fleet_common.qos import (COMMAND_PUB_QOS, COMMAND_QOS, PROGRESS_QOS, PUBLISHER_DEPTH, STATE_PUB_QOS,
                                  STATE_QOS, STATUS_PUB_QOS, TF_QOS)
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    classes = _message_classes()
    payload = _payloads(classes, len(vehicles))
    n = len(vehicles)

    sim = Node('fleet_sim')
    clock_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)        # as the simulator's
    sim_pubs = [(sim.create_publisher(classes['Clock'], '/clock', clock_qos), payload['Clock']),
                (sim.create_publisher(classes['TFMessage'], '/tf', TF_QOS), payload['TFMessage'])]
    for name in vehicles:
        for suffix, kind in VEHICLE_STREAMS[:3]:
            sim_pubs.append((sim.create_publisher(classes[kind], f'/{name}/{suffix}', STATE_PUB_QOS), payload[kind]))
    wrenches = {'count': 0}

    def publish_step():
        for publisher, data in sim_pubs:
            _publish(publisher, data, counter)

    def on_wrench(_data):
        counter.taken += 1
        wrenches['count'] += 1
        if wrenches['count'] == n:
            wrenches['count'] = 0
            if on_step_done():
                publish_step()

    for name in vehicles:
        sim.create_subscription(classes['WrenchStamped'], f'/{name}/wrench_cmd', on_wrench, COMMAND_QOS, raw=True)
    sim.create_subscription(classes['Clock'], '/fleet_recorder/progress', _taker(counter), PROGRESS_QOS, raw=True)

    supervisor = Node('nsb_supervisor')
    mu_pubs = [supervisor.create_publisher(classes['AccelStamped'], f'/{name}/hand_accel_cmd', COMMAND_PUB_QOS)
               for name in vehicles]
    status_pub = supervisor.create_publisher(classes['FleetStatus'], '/fleet/status', STATUS_PUB_QOS)
    markers_pub = supervisor.create_publisher(classes['MarkerArray'], '/fleet/markers', PUBLISHER_DEPTH)
    odoms = {'count': 0, 'steps': 0}

    def on_supervisor_odom(_data):
        counter.taken += 1
        odoms['count'] += 1
        if odoms['count'] == n:
            odoms['count'] = 0
            for publisher in mu_pubs:
                _publish(publisher, payload['AccelStamped'], counter)
            _publish(status_pub, payload['FleetStatus'], counter)
            odoms['steps'] += 1
            if odoms['steps'] % 2 == 0:
                _publish(markers_pub, payload['MarkerArray'], counter)

    for name in vehicles:
        supervisor.create_subscription(classes['Odometry'], f'/{name}/odom', on_supervisor_odom, STATE_QOS, raw=True)
        supervisor.create_subscription(classes['TwistStamped'], f'/{name}/water_velocity', _taker(counter),
                                       STATE_QOS, raw=True)

    controller_qos = (STATE_QOS, COMMAND_QOS, COMMAND_PUB_QOS, STATE_PUB_QOS)
    controllers = [_controller(name, classes, payload, counter, controller_qos) for name in vehicles]
    recorder = _recorder(vehicles, classes, payload, counter, (STATE_QOS, TF_QOS, PROGRESS_QOS))
    return [sim, supervisor, *controllers, recorder], publish_step


def _taker(counter: Counter):
    def take(_data):
        counter.taken += 1
    return take


def _controller(name: str, classes, payload, counter: Counter, qos):
    """Answers a step once its odom and its mu are both in (in either order)."""
    from rclpy.node import Node
    state_qos, command_qos, command_pub_qos, state_pub_qos = qos
    node = Node('hand_position_controller', namespace=f'/{name}')
    wrench_pub = node.create_publisher(classes['WrenchStamped'], 'wrench_cmd', command_pub_qos)
    hand_pub = node.create_publisher(classes['HandState'], 'hand_state', state_pub_qos)
    seen = {'odom': 0, 'mu': 0}

    def on(kind):
        def callback(_data):
            counter.taken += 1
            seen[kind] += 1
            if seen['odom'] == seen['mu']:
                _publish(wrench_pub, payload['WrenchStamped'], counter)
                _publish(hand_pub, payload['HandState'], counter)
        return callback

    node.create_subscription(classes['Odometry'], 'odom', on('odom'), state_qos, raw=True)
    node.create_subscription(classes['TwistStamped'], 'water_velocity', _taker(counter), state_qos, raw=True)
    node.create_subscription(classes['AccelStamped'], 'hand_accel_cmd', on('mu'), command_qos, raw=True)
    return node


def _recorder(vehicles: List[str], classes, payload, counter: Counter, qos):
    """Takes every stream; says a step is complete once it holds each vehicle's hand_state of it."""
    from rclpy.node import Node
    state_qos, tf_qos, progress_qos = qos
    node = Node('fleet_recorder')
    progress_pub = node.create_publisher(classes['Clock'], '/fleet_recorder/progress', progress_qos)
    hands = {'count': 0}

    def on_hand_state(_data):
        counter.taken += 1
        hands['count'] += 1
        if hands['count'] == len(vehicles):
            hands['count'] = 0
            _publish(progress_pub, payload['Clock'], counter)

    topics = [('/clock', 'Clock', state_qos), ('/tf', 'TFMessage', tf_qos), ('/fleet/status', 'FleetStatus', state_qos),
              ('/fleet/markers', 'MarkerArray', state_qos)]
    topics += [(f'/{name}/{suffix}', kind, state_qos) for name in vehicles for suffix, kind in VEHICLE_STREAMS]
    for topic, kind, profile in topics:
        callback = on_hand_state if topic.endswith('/hand_state') else _taker(counter)
        node.create_subscription(classes[kind], topic, callback, profile, raw=True)
    return node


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
    counter = Counter()
    vehicles = [f'auv{i}' for i in range(vehicle_count)]
    progress = {'step': 0, 'marks': {}}

    def on_step_done() -> bool:
        progress['step'] += 1
        if progress['step'] in (warmup, warmup + steps):
            progress['marks'][progress['step']] = (time.perf_counter(), time.process_time(), counter.published,
                                                   counter.taken)
        return progress['step'] < warmup + steps

    nodes, start = _build(vehicles, counter, on_step_done)
    executor = make_executor()
    for node in nodes:
        executor.add_node(node)
    try:
        _wait_for_matches(nodes, executor)
        start()
        deadline = time.monotonic() + 60.0 + steps * 1.0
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
