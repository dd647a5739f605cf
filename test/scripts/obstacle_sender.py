"""Publish a known fleet_msgs/ObstacleTrackArray until killed (test helper process)."""
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from fleet_msgs.msg import ObstacleTrack, ObstacleTrackArray


def main():
    rclpy.init()
    node = rclpy.create_node('obstacle_sender')
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(ObstacleTrackArray, '/obstacles', qos)
    msg = ObstacleTrackArray()
    msg.header.frame_id = 'world_ned'
    for k in range(int(sys.argv[1]) if len(sys.argv) > 1 else 2):
        track = ObstacleTrack()
        track.header.frame_id = 'world_ned'
        track.id = f'rock{k}'
        track.position_ned.x, track.position_ned.y, track.position_ned.z = 100.0 + k, -10.0, 0.0
        track.velocity_ned.x, track.velocity_ned.y = 0.5 * k, -0.25
        track.radius_m = 10.0
        track.avoidance_radius_m = 20.0 + k
        msg.obstacles.append(track)

    def tick():
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)

    node.create_timer(0.05, tick)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
