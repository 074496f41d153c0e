# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The frames (REP-103) and the rotations between them; numpy only.

``base_link`` (x forward, y left, z up), ``odom`` (the world), ``tool`` (the tube's force
sensor on the hexapod's front).
"""

import math

import numpy as np

TOOL_ORIGIN = np.array([0.25, 0.0, 0.0])
"""The hexapod's tool frame (the tube's force sensor) in ``base_link``, m: the body's front."""
TOOL_AXIS = np.array([1.0, 0.0, 0.0])
"""The tube's axis (base_link and tool frame: the tool frame's axes are base_link's)."""


def cross(a, b):
    """
    Return ``a x b`` of two 3-vectors, bit for bit ``np.cross``'s.

    In floats: ``np.cross`` on 3-vectors costs some 28 us here against 1.4 us, and the
    simulator and the gait take several every step.
    """
    a1, a2, a3 = np.asarray(a, dtype=float).tolist()
    b1, b2, b3 = np.asarray(b, dtype=float).tolist()
    return np.array([a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1])


def roll_pitch_yaw(quaternion):
    """Return ``(roll, pitch, yaw)`` (rad) of a unit quaternion ``(x, y, z, w)`` (ZYX order)."""
    x, y, z, w = quaternion
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def rotation_matrix(roll, pitch, yaw):
    """Rotation body -> world for ZYX Euler angles (rad)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def level_rotation(roll, pitch):
    """Return ``R_y(pitch) R_x(roll)``: base_link vectors in the level (yaw-aligned) frame."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])


def tool_wrench_on_body(wrench):
    """
    Return ``(force, moment)`` on the body of the tool sensor's ``(Fx Fy Fz Mx My Mz)``.

    The sensor's axes are base_link's; the moment is moved from the sensor to the body's origin,
    ``M_b = M_s + TOOL_ORIGIN x F``.
    """
    wrench = np.asarray(wrench, dtype=float)
    return wrench[:3], wrench[3:6] + cross(TOOL_ORIGIN, wrench[:3])
