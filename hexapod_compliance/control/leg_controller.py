# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
One leg's controller in joint space: kinematics around the per-leg force tracking.

Measured joint angles give the foot position (forward kinematics); the reference foot position
arrives in ``base_link`` and is moved into the leg's mount frame; the force tracking
(:class:`~hexapod_compliance.control.force_tracking.ForceTrackingController`) tracks F_r along
the normal for a stance leg from its touchdown on, and follows the reference otherwise; the
commanded foot position goes back to joint angles through the inverse kinematics, always inside
the joint limits (an unreachable foot position gives the closest pose and says so, and the force
tracking goes on from that pose: it does not wind up beyond the leg's reach).
"""

from dataclasses import dataclass

from hexapod_compliance.control.force_tracking import ForceTrackingController
import numpy as np


@dataclass(frozen=True)
class LegCommand:
    """A cycle's result: joint angles to command (rad), and whether the foot target was met."""

    joints: np.ndarray
    reachable: bool
    position_error: float


class LegController:
    """
    Joint-space control of one leg.

    Parameters
    ----------
    mount : LegMount
        The leg's mount and kinematics (:mod:`hexapod_compliance.locomotion.body`).
    config : ForceTrackingConfig

    """

    def __init__(self, mount, config=None):
        self.mount = mount
        self.tracking = ForceTrackingController(config)

    def update(self, dt, joints, wrench, in_contact, stance, foot_reference, desired_force):
        """
        Run one cycle and return the :class:`LegCommand`.

        ``joints`` measured (rad); ``wrench`` the filtered foot wrench (N, axes of
        ``base_link``, at least 3 values); ``foot_reference`` in ``base_link`` (m);
        ``desired_force`` F_r (N). Raises ValueError on non-finite input.
        """
        kinematics = self.mount.kinematics
        foot = kinematics.forward(joints)
        reference = self.mount.body_to_leg(foot_reference)
        command = self.tracking.update(dt, np.asarray(wrench, dtype=float)[:3], bool(in_contact),
                                       foot, reference, float(desired_force),
                                       stance=bool(stance))
        solution = kinematics.inverse(command)
        if not solution.reachable:
            self.tracking.limit(kinematics.forward(solution.joints))
        return LegCommand(solution.joints, solution.reachable, solution.position_error)
