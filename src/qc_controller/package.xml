<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>qc_controller</name>
  <version>0.1.0</version>
  <description>LQR full-state feedback controller node (gains set or designed by python-control).</description>
  <maintainer email="dev@quarter-car-sil.invalid">quarter-car SIL developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>qc_model</exec_depend>
  <exec_depend>qc_common</exec_depend>
  <exec_depend>qc_road</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- rosdep has no key for python-control (control) or OSQP (osqp, the mpc law): ./setup.sh
       installs them from PyPI -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
