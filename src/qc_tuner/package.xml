<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>qc_tuner</name>
  <version>0.1.0</version>
  <description>Particle-swarm tuner of the controller gains (the paper Gbest-IWM PSO and standard variants), over the middleware or offline.</description>
  <maintainer email="dev@quarter-car-sil.invalid">quarter-car SIL developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>qc_model</exec_depend>
  <exec_depend>qc_common</exec_depend>
  <exec_depend>qc_client</exec_depend>
  <exec_depend>qc_bag</exec_depend>
  <exec_depend>qc_analysis</exec_depend>
  <exec_depend>qc_road</exec_depend>
  <exec_depend>qc_plant</exec_depend>
  <exec_depend>qc_controller</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
