<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quadfloat_ros</name>
  <version>0.1.0</version>
  <description>
    ROS 2 software of the Quad-float, an amphibious quad-rotor that floats on a pontoon
    and sails inside sewer pipes: simulated plant, BNO055 IMU and VL53L0X LiDAR drivers,
    x/y/yaw PI controllers, motor mixer, bag recording and replay.
  </description>
  <maintainer email="quadfloat-dev@example.com">Quad-float developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every import of the package and its launch file (test/test_package_xml.py checks).
       Keys marked "local" are not in the ROS rosdep database: rosdep/quadfloat.yaml
       defines them (README.md, "On a full ROS 2 install"). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- PyPI has no wheel: make .venv builds it from vendor/tf2_msgs -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- teensy_bridge is a managed node; quadfloat sim and the launch file drive it -->
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- launch/quadfloat.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- teensy_bridge: the Teensy's USB serial port -->
  <exec_depend>python3-serial</exec_depend>
  <!-- local: quadfloat view's Foxglove WebSocket server and schemas (PyPI only) -->
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <!-- local: the view's client (view/client.py: what the Foxglove app does first) and the
       protobuf decoding of the scene it receives (PyPI wheels, pinned) -->
  <exec_depend>python3-websockets-pip</exec_depend>
  <exec_depend>python3-protobuf-pip</exec_depend>
  <!-- local: the bag reader, typestore, QoS format and SQLite writer (PyPI only) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- local: the bags' MCAP writer (mcap.Writer) and crash salvage (StreamReader) -->
  <exec_depend>python3-mcap-pip</exec_depend>
  <!-- local: LZ4 chunks of MCAP bags (import lz4.frame) -->
  <exec_depend>python3-lz4</exec_depend>
  <!-- local: zstd chunks and messages; `from backports import zstd` below Python 3.14
       (compression.zstd from 3.14 on).  Not python3-zstandard: that is another module
       (zstandard) with another API, which this package does not import. -->
  <exec_depend>python3-backports-zstd-pip</exec_depend>
  <!-- local: python-control, quadfloat tune's cross-check of the loop margins
       (stability_margins, disk_margins; core/robustness.py) and the PI design tests -->
  <exec_depend>python3-control-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <!-- test_package_xml.py reads package.xml with it -->
  <test_depend>python3-catkin-pkg</test_depend>
  <!-- local: mcap_ros2 (independent decoder of the bags) -->
  <test_depend>python3-mcap-ros2-support-pip</test_depend>
  <!-- the URDF parser ROS's Python tools use (test_urdf.py) -->
  <test_depend>urdfdom_py</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
