<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>finger_core</name>
  <version>0.1.0</version>
  <description>ROS-free maths of the tendon-driven finger: kinematics (Eq. 12), coupling (Eq. 17), tendon matrix (Eqs. 3, 4, 18), configuration.</description>
  <maintainer email="maintainers@tendon-finger.dev">Tendon finger maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>python3-setuptools</buildtool_depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
