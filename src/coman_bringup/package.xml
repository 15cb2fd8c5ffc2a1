<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>coman_bringup</name>
  <version>0.1.0</version>
  <description>Bringup of the COMAN graph: the coman command, launch files, scenarios, reports.</description>
  <maintainer email="coman-wbc@example.org">COMAN WBC developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>coman_description</exec_depend>
  <exec_depend>coman_ros</exec_depend>
  <exec_depend>coman_sim_bridge</exec_depend>
  <exec_depend>coman_impedance</exec_depend>
  <exec_depend>coman_wbc</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
