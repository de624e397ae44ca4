<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>slung_sim</name>
  <version>0.1.0</version>
  <description>Slung-load tunnel lab: compound-pendulum physics, image-doublet wall aerodynamics, divergence monitor, closed-loop simulator and wall-aero nodes, and bag record, playback and comparison.</description>
  <maintainer email="maintainers@slung-load-tunnel-lab.org">slung-load tunnel lab maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>slung_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <!-- rosbags (bag record and playback) and mcap (recovery) have no rosdep keys: they
       are pinned in the repository's requirements.txt and installed by setup.sh. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
