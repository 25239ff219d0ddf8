<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>robur_cdr</name>
  <version>0.1.0</version>
  <description>Readers of the serialized (CDR) bytes of the messages on the ROBUR lockstep path (sensor_msgs/JointState for hw_sim and the controller, so that neither depends on the other; the drive positions of robur_msgs/DrivesStatus for wing_markers); plain struct, no rclpy.</description>
  <maintainer email="robur-dev@robur-project.org">robur developers</maintainer>
  <license>Apache-2.0</license>

  <test_depend>python3-pytest</test_depend>
  <test_depend>rclpy</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>robur_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
