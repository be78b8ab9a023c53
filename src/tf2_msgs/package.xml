<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.19</version>
  <description>
    The tf2_msgs/TFMessage of /tf and /tf_static, generated from its upstream definition
    (ros2/geometry2, jazzy) for machines without /opt/ros/jazzy, where tf2_msgs is not
    among the pip wheels. Only the message; the upstream services and actions are left out.
  </description>
  <maintainer email="hylos@example.com">Hylos posture suite</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
