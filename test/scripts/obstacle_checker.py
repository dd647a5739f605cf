"""Receive one fleet_msgs/ObstacleTrackArray and check its content (test helper process).

Exit code 0: the expected message arrived intact; 1: wrong content; 3: timeout.
"""
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from fleet_msgs.msg import ObstacleTrackArray


def check(msg, count):
    assert msg.header.frame_id == 'world_ned', msg.header.frame_id
    assert len(msg.obstacles) == count, len(msg.obstacles)
    for k, track in enumerate(msg.obstacles):
        assert track.id == f'rock{k}', track.id
        assert track.header.frame_id == 'world_ned'
        assert (track.position_ned.x, track.position_ned.y, track.position_ned.z) == (100.0 + k, -10.0, 0.0)
        assert (track.velocity_ned.x, track.velocity_ned.y, track.velocity_ned.z) == (0.5 * k, -0.25, 0.0)
        assert track.radius_m == 10.0 and track.avoidance_radius_m == 20.0 + k


def main():
    count = int(sys.argv[1])
    timeout_s = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
    rclpy.init()
    node = rclpy.create_node('obstacle_checker')
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    received = []
    node.create_subscription(ObstacleTrackArray, '/obstacles', received.append, qos)
    deadline = time.monotonic() + timeout_s
    while not received and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    code = 3
    if received:
        try:
            check(received[0], count)
            print('content ok')
            code = 0
        except AssertionError as err:
            print(f'bad content: {err}')
            code = 1
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(code)


if __name__ == '__main__':
    main()
