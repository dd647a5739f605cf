<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fleet_bench</name>
  <version>0.1.0</version>
  <description>Benchmark and soak test of auv-fleet (make bench, make soak): what the ROS 2 graph costs against the same work in one process.</description>
  <maintainer email="auv-fleet@example.com">auv-fleet developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>auv_model</exec_depend>
  <exec_depend>fleet_common</exec_depend>
  <exec_depend>fleet_mission</exec_depend>
  <exec_depend>fleet_scenario</exec_depend>
  <exec_depend>fleet_analysis</exec_depend>
  <exec_depend>hand_position_ctrl</exec_depend>
  <exec_depend>nsb_controller</exec_depend>
  <!-- message types its probe processes and the messaging floor (lockstep_floor) publish and read -->
  <exec_depend>fleet_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- From PyPI, pinned in tools/requirements-tools.txt (see fleet_mission's package.xml). -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
