"""Scenario poses as Drake transforms."""

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from coupled_dmp.station.scenario import Pose


def pose_to_rigid_transform(pose: Pose) -> RigidTransform:
    """The ``RigidTransform`` of a scenario :class:`~coupled_dmp.station.scenario.Pose`: its
    translation in m, its roll-pitch-yaw in degrees (Drake's extrinsic x-y-z)."""
    return RigidTransform(RollPitchYaw(np.deg2rad(pose.rpy_deg)), np.asarray(pose.xyz_m, float))
