<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>qc_common</name>
  <version>0.1.0</version>
  <description>What every quarter-car SIL node shares: JointState wire format, topic names, QoS, episode messages, the lock-step spinner, parameter helpers, node start-up.</description>
  <maintainer email="dev@quarter-car-sil.invalid">quarter-car SIL developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>qc_model</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
