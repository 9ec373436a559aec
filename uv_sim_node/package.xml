<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uv_sim_node</name>
  <version>0.1.0</version>
  <description>Underwater vehicle simulator (6-DOF RK4 dynamics, thrusters, current, sonar against
    terrain), the surface-vehicle link, and in-process batch runs.</description>
  <maintainer email="maintainers@uv-sim.example.org">uv-sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>uv_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
