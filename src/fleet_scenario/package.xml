<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fleet_scenario</name>
  <version>0.1.0</version>
  <description>Mission scenarios for auv-fleet: the schema (every field from the node parameter specs), validation and the parameter files of each node. ROS-free.</description>
  <maintainer email="auv-fleet@example.com">auv-fleet developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>auv_model</exec_depend>
  <exec_depend>fleet_common</exec_depend>
  <exec_depend>auv_fleet_sim</exec_depend>
  <exec_depend>hand_position_ctrl</exec_depend>
  <exec_depend>nsb_controller</exec_depend>
  <exec_depend>fleet_comms</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
