<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fleet_mission</name>
  <version>0.1.0</version>
  <description>Mission orchestration and recording for auv-fleet: fleet_mission run, the recorder node, the live view, campaigns.</description>
  <maintainer email="auv-fleet@example.com">auv-fleet developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>auv_model</exec_depend>
  <exec_depend>fleet_msgs</exec_depend>
  <exec_depend>fleet_common</exec_depend>
  <exec_depend>auv_fleet_sim</exec_depend>
  <exec_depend>hand_position_ctrl</exec_depend>
  <exec_depend>nsb_controller</exec_depend>
  <exec_depend>fleet_scenario</exec_depend>
  <exec_depend>fleet_comms</exec_depend>
  <exec_depend>fleet_analysis</exec_depend>
  <!-- message types it records, reads back from bags and probes with -->
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <!-- From PyPI, pinned in tools/requirements-tools.txt and installed by tools/bootstrap.sh; the
       keys have rosdep's "-pip" form (not resolved with rosdep here; colcon ignores keys that are
       not packages of the workspace). -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <!-- The live view (fleet_mission run with the foxglove option), pinned in tools/requirements-viz.txt; imported only then. -->
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <!-- Campaigns (fleet_mission campaign), pinned in tools/requirements-campaign.txt. -->
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>

  <test_depend>builtin_interfaces</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
