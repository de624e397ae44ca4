<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>slung_vision</name>
  <version>0.1.0</version>
  <description>Slung-load tunnel lab: swing angles tracked from recorded tunnel video, a renderer with ground truth, and drag from the trailing angle.</description>
  <maintainer email="maintainers@slung-load-tunnel-lab.org">slung-load tunnel lab maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>slung_interfaces</exec_depend>
  <exec_depend>slung_sim</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
