<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hylos_description</name>
  <version>0.1.0</version>
  <description>The Hylos rover: geometry, masses and limits (hylos.yaml), the Geometry loader, the frame conventions and the URDF generator.</description>
  <maintainer email="hylos@example.com">Hylos posture suite maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
