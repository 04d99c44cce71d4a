<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>qc_bag</name>
  <version>0.1.0</version>
  <description>The only rosbag2 (MCAP) reading and writing in the workspace: bag writer and reader, bag info, the record and replay executables.</description>
  <maintainer email="dev@quarter-car-sil.invalid">quarter-car SIL developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>qc_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- rosdep has no key for mcap and mcap-ros2-support: ./setup.sh installs them from PyPI -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
