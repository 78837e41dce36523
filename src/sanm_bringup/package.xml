<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sanm_bringup</name>
  <version>0.1.0</version>
  <description>Running the graph: recorder to MCAP bags, bag tools (info, play, report), the demo of comparison groups A-F.</description>
  <maintainer email="dev@sanm-transport.invalid">sanm-transport developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sanm_msgs</exec_depend>
  <exec_depend>sanm_common</exec_depend>
  <exec_depend>cable_sim</exec_depend>
  <exec_depend>sanm_payload_controller</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
