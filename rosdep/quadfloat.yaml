# rosdep keys that quadfloat_ros needs and the ROS rosdep database (rosdistro's
# rosdep/python.yaml) lacks: checked against a 2025 copy of it, which has python3-numpy,
# python3-scipy, python3-yaml, python3-matplotlib and python3-pytest-timeout but none of
# these.  The keys ending in -pip are on PyPI only (no Debian or Ubuntu package);
# python3-lz4 is the Debian/Ubuntu package of the same name.
#
# Use (once per machine; README.md, "On a full ROS 2 install"):
#   echo "yaml file://$PWD/rosdep/quadfloat.yaml" | \
#     sudo tee /etc/ros/rosdep/sources.list.d/50-quadfloat.list
#   rosdep update
# Should rosdistro later define one of these keys, its own definition wins (its
# 20-default.list comes first).
python3-backports-zstd-pip:
  debian:
    pip:
      packages: [backports.zstd]
  ubuntu:
    pip:
      packages: [backports.zstd]
python3-control-pip:
  debian:
    pip:
      packages: [control]
  ubuntu:
    pip:
      packages: [control]
python3-lz4:
  debian: [python3-lz4]
  ubuntu: [python3-lz4]
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-mcap-ros2-support-pip:
  debian:
    pip:
      packages: [mcap-ros2-support]
  ubuntu:
    pip:
      packages: [mcap-ros2-support]
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
python3-foxglove-sdk-pip:
  debian:
    pip:
      packages: [foxglove-sdk]
  ubuntu:
    pip:
      packages: [foxglove-sdk]
python3-protobuf-pip:
  debian:
    pip:
      packages: [protobuf]
  ubuntu:
    pip:
      packages: [protobuf]
python3-websockets-pip:
  debian:
    pip:
      packages: [websockets]
  ubuntu:
    pip:
      packages: [websockets]
