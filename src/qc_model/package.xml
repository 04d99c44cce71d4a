<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>qc_model</name>
  <version>0.1.0</version>
  <description>ROS-free quarter-car model: vehicle parameters and presets, state-space model, exact discretisation, state conventions and their transforms, the shared ranges.</description>
  <maintainer email="dev@quarter-car-sil.invalid">quarter-car SIL developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
