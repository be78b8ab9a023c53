<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hylos_bringup</name>
  <version>0.1.0</version>
  <description>Parameters, launch files and the scenario runner of the Hylos posture suite.</description>
  <maintainer email="hylos@example.com">Hylos posture suite maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hylos_description</exec_depend>
  <exec_depend>hylos_common</exec_depend>
  <exec_depend>hylos_posture</exec_depend>
  <exec_depend>hylos_sim_bridge</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>
  <exec_depend>python3-pyarrow</exec_depend>
  <exec_depend>python3-ray</exec_depend>
  <exec_depend>python3-pybullet</exec_depend>
  <exec_depend>python3-imageio</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-foxglove-sdk</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
