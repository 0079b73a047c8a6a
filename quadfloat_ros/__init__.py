"""quadfloat_ros: ROS 2 software of the Quad-float amphibious quad-rotor."""

from quadfloat_ros.errors import QuadfloatError

__all__ = ['QuadfloatError']
