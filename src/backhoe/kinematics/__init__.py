"""Kinematics: the DH chain (:mod:`.chain`), forward kinematics (:mod:`.forward`; the tip and its
Jacobian also compiled, :mod:`.compiled`, with numba) and inverse kinematics (:mod:`.inverse`)."""

from backhoe.kinematics.chain import dh_transform
from backhoe.kinematics.forward import (
    bucket_angle,
    com_positions,
    digging_plane,
    frame_transforms,
    tip_jacobian,
    tip_position,
)
from backhoe.kinematics.inverse import BRANCHES, IKResult, inverse_kinematics

__all__ = [
    "dh_transform",
    "frame_transforms",
    "tip_position",
    "com_positions",
    "tip_jacobian",
    "bucket_angle",
    "digging_plane",
    "inverse_kinematics",
    "IKResult",
    "BRANCHES",
]
