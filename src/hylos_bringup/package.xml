<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hylos_bringup</name>
  <version>0.1.0</version>
  <description>Parameters, launch files and the scenario runner of the Hylos posture suite.</description>
  <maintainer email="hylos@example.com">Hylos posture suite maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hylos_posture</exec_depend>
  <exec_depend>hylos_sim_bridge</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
