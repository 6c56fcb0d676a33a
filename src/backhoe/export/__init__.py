"""Export a machine to other tools: URDF (ROS, Gazebo, Pinocchio) and MJCF (MuJoCo).

:func:`to_urdf` writes the open chain; :func:`to_mjcf` adds the cylinders as actuators between
their pins and the bucket four-bar closed by an equality constraint. Frames, gravity and what is
approximated: docs/export.md.
"""

from backhoe.export.mjcf import to_mjcf
from backhoe.export.urdf import to_urdf

__all__ = ["to_urdf", "to_mjcf"]
