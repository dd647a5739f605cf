<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fleet_comms</name>
  <version>0.1.0</version>
  <description>The acoustic link between the vehicles and the topside: a TDMA schedule, a seeded channel model (frame time, propagation delay, range-dependent loss) and the compact fixed-point frames it carries. ROS-free; the acoustic_link node carries the fleet through it.</description>
  <maintainer email="auv-fleet@example.com">auv-fleet developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>auv_model</exec_depend>
  <exec_depend>fleet_common</exec_depend>
  <exec_depend>fleet_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
