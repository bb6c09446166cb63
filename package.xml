<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trc_monitor</name>
  <version>0.1.0</version>
  <description>
    Train ride comfort (TRC) on railway slab track: a rolling Sperling W_z monitor for carbody
    accelerometers, the TC x VC prediction model of Sadeghi et al., and an offline
    vehicle/slab-track interaction model. Builds its interfaces (trc_monitor_msgs, msg_defs/)
    into the same install prefix.
  </description>
  <maintainer email="trc-monitor@users.noreply.github.com">trc_monitor maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every key below is checked against rosdep/keys-verified.txt (test/test_package_deps.py).
       Pip-only packages (no rosdep key) are in requirements-ros.txt and requirements-ros-test.txt. -->
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>ament_cmake_python</buildtool_depend>
  <!-- msg_defs/ (trc_monitor_msgs), built by CMakeLists.txt -->
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>ament_cmake_pytest</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>mcap-ros2-support</test_depend>
  <test_depend>python-duckdb-pip</test_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
