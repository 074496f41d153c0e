# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Kinematics of one three-joint leg, from the rig paper's D-H table.

Joint angles are the paper's (Table 1): root ``theta1`` (abduction about the body's x axis),
hip ``theta2`` (angle of the thigh below the body's forward axis) and knee ``theta3`` (interior
angle between thigh and shank). Standard D-H (``Rz(theta) Tz(d) Tx(a) Rx(alpha)``) with the
joint-to-D-H map ``theta_dh = sign * theta + offset``:

====  ======  =====  ======  ==========================
link  alpha   a [m]  d [m]   theta_dh
====  ======  =====  ======  ==========================
1     90 deg  0      0       theta1
2     0       L2     0       90 deg - theta2
3     0       L3     0       180 deg - theta3
====  ======  =====  ======  ==========================

The D-H base frame has z0 along the body's +x (forward) and x0 along the body's -z (down), so the
foot position in the leg's mount frame (axes parallel to ``base_link``, REP-103, origin at the
root joint) is::

    psi2 = theta2,  psi3 = theta2 + theta3 - pi        (link directions below +x)
    f = L2 cos psi2 + L3 cos psi3                      (forward reach)
    h = L2 sin psi2 + L3 sin psi3                      (reach down the leg plane)
    p = (f, side * h sin theta1, -h cos theta1)

``side`` is +1 for a leg whose positive root angle swings the foot to +y (left legs) and -1 for
its mirror image (right legs), so positive ``theta1`` is always abduction (outward).
The rig works in the knee-behind branch: the thigh points back and down, the shank forward and
down, which keeps a 0.2 m body height and a 0.15 m stride inside the joint limits.
"""

from dataclasses import dataclass
import math

import numpy as np

L2 = 0.103
"""Thigh length (link 2), m."""
L3 = 0.141
"""Shank length (link 3), m."""

JOINT_LIMITS = np.radians([[-35.0, 45.0], [74.0, 168.0], [49.0, 148.0]])
"""Joint limits (rows theta1, theta2, theta3; columns lower, upper), rad."""

DH_TABLE = (
    # (alpha, a, d, sign, offset) per link; theta_dh = sign * theta + offset.
    (math.pi / 2.0, 0.0, 0.0, 1.0, 0.0),
    (0.0, L2, 0.0, -1.0, math.pi / 2.0),
    (0.0, L3, 0.0, -1.0, math.pi),
)
"""The D-H table above, used by :func:`dh_forward` (the reference the closed form must match)."""

_BODY_FROM_DH_BASE = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


class UnreachableTarget(ValueError):
    """A foot target that no joint configuration within the limits reaches."""


@dataclass(frozen=True)
class IKSolution:
    """
    Result of :meth:`LegKinematics.inverse`.

    Attributes
    ----------
    joints : ndarray, shape (3,)
        Joint angles (rad), always inside the joint limits.
    reachable : bool
        False when the target was out of reach or out of the limits; ``joints`` is then the
        clamped pose and ``position_error`` says how far its foot is from the target.
    position_error : float
        Distance (m) between the foot at ``joints`` and the requested target.

    """

    joints: np.ndarray
    reachable: bool
    position_error: float


class LegKinematics:
    """
    Forward, inverse and differential kinematics of one leg in its mount frame.

    Parameters
    ----------
    side : {+1, -1}
        +1 when positive ``theta1`` swings the foot to +y (left legs, rig legs), -1 for right legs.
    l2, l3 : float
        Link lengths (m).
    limits : array_like, shape (3, 2)
        Joint limits (rad).

    """

    def __init__(self, side=1, l2=L2, l3=L3, limits=JOINT_LIMITS):
        if side not in (1, -1):
            raise ValueError(f'side must be +1 or -1, got {side!r}')
        self.side = float(side)
        self.l2 = float(l2)
        self.l3 = float(l3)
        self.limits = np.array(limits, dtype=float)
        if self.limits.shape != (3, 2) or np.any(self.limits[:, 0] >= self.limits[:, 1]):
            raise ValueError('limits must be a (3, 2) array of increasing (lower, upper) pairs')

    def forward(self, joints):
        """Return the foot position (m, mount frame) for ``(theta1, theta2, theta3)`` (rad)."""
        t1, t2, t3 = _finite_triple(joints, 'joints')
        psi3 = t2 + t3 - math.pi
        f = self.l2 * math.cos(t2) + self.l3 * math.cos(psi3)
        h = self.l2 * math.sin(t2) + self.l3 * math.sin(psi3)
        return np.array([f, self.side * h * math.sin(t1), -h * math.cos(t1)])

    def jacobian(self, joints):
        """Return the Jacobian d(foot position)/d(joints), shape (3, 3), m/rad."""
        t1, t2, t3 = _finite_triple(joints, 'joints')
        psi3 = t2 + t3 - math.pi
        s1, c1 = math.sin(t1), math.cos(t1)
        f = self.l2 * math.cos(t2) + self.l3 * math.cos(psi3)
        h = self.l2 * math.sin(t2) + self.l3 * math.sin(psi3)
        df3, dh3 = -self.l3 * math.sin(psi3), self.l3 * math.cos(psi3)
        # Columns: d/dtheta1, d/dtheta2 (df = -h, dh = f), d/dtheta3 (df3, dh3).
        return np.array([
            [0.0, -h, df3],
            [self.side * h * c1, self.side * f * s1, self.side * dh3 * s1],
            [h * s1, -f * c1, -dh3 * c1],
        ])

    def within_limits(self, joints, tolerance=1e-9):
        """Tell whether every joint angle lies inside its limits (with ``tolerance`` rad)."""
        q = np.asarray(joints, dtype=float)
        return bool(np.all(q >= self.limits[:, 0] - tolerance)
                    and np.all(q <= self.limits[:, 1] + tolerance))

    def clamp(self, joints):
        """Clamp joint angles into the limits; NaN is refused with :class:`ValueError`."""
        q = np.array(_finite_triple(joints, 'joints'))
        return np.clip(q, self.limits[:, 0], self.limits[:, 1])

    def inverse(self, target):
        """
        Solve for the joint angles that put the foot at ``target`` (m, mount frame).

        Law of cosines in the leg plane: with d the hip-foot distance,
        ``cos theta3 = (L2^2 + L3^2 - d^2) / (2 L2 L3)`` and
        ``theta2 = atan2(h, f) + acos((L2^2 + d^2 - L3^2) / (2 L2 d))``. The leg plane is found
        from the root angle with the foot below the root axis (h > 0), or above it where only that
        fits the limits. A target out of reach is moved onto the shell the knee's limits allow
        (:meth:`reach`: a leg stretched too far ends at its longest, not folded), the angles are
        clamped to the limits, and the result says ``reachable=False`` and how far the foot
        ends up. A non-finite target raises :class:`ValueError`.
        """
        p = np.array(_finite_triple(target, 'target'))
        radius = math.hypot(p[1], p[2])
        candidates = []
        for sign in (1.0, -1.0):
            t1 = math.atan2(sign * self.side * p[1], -sign * p[2]) if radius > 0.0 else 0.0
            candidates.append(self._planar_inverse(t1, p[0], sign * radius))
        exact = [q for q, in_reach in candidates if in_reach and self.within_limits(q)]
        if exact:
            q = exact[0]
        else:
            clamped = [np.clip(q, self.limits[:, 0], self.limits[:, 1]) for q, _ in candidates]
            q = min(clamped, key=lambda c: np.linalg.norm(self.forward(c) - p))
        error = float(np.linalg.norm(self.forward(q) - p))
        return IKSolution(joints=q, reachable=bool(exact) and error < 1e-9, position_error=error)

    def reach(self):
        """Return the hip-foot distances (m) the knee's limits allow: ``(d_min, d_max)``."""
        def distance(knee):
            cosine = 2.0 * self.l2 * self.l3 * math.cos(knee)
            return math.sqrt(self.l2 ** 2 + self.l3 ** 2 - cosine)
        return distance(self.limits[2, 0]), distance(self.limits[2, 1])

    def _planar_inverse(self, t1, f, h):
        d = math.hypot(f, h)
        d_min, d_max = self.reach()
        d_clamped = min(max(d, d_min), d_max)
        cos_knee = (self.l2 ** 2 + self.l3 ** 2 - d_clamped ** 2) / (2.0 * self.l2 * self.l3)
        cos_hip = (self.l2 ** 2 + d_clamped ** 2 - self.l3 ** 2) / (2.0 * self.l2 * d_clamped)
        t3 = math.acos(min(1.0, max(-1.0, cos_knee)))
        t2 = math.atan2(h, f) + math.acos(min(1.0, max(-1.0, cos_hip)))
        return np.array([t1, t2, t3]), d_min - 1e-9 <= d <= d_max + 1e-9

    def inverse_or_raise(self, target):
        """Solve like :meth:`inverse`, but raise :class:`UnreachableTarget` instead of clamping."""
        solution = self.inverse(target)
        if not solution.reachable:
            raise UnreachableTarget(
                f'foot target {np.round(target, 4).tolist()} m is out of reach '
                f'(closest pose misses it by {solution.position_error:.4f} m)')
        return solution.joints


def dh_transform(alpha, a, d, theta):
    """Return the D-H homogeneous transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` (4 x 4)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ])


def dh_forward(joints, table=DH_TABLE):
    """Chain the D-H transforms: foot position in the body-aligned mount frame (left leg)."""
    transform = np.eye(4)
    for (alpha, a, d, sign, offset), theta in zip(table, joints):
        transform = transform @ dh_transform(alpha, a, d, sign * theta + offset)
    return _BODY_FROM_DH_BASE @ transform[:3, 3]


def _finite_triple(values, name):
    array = np.asarray(values, dtype=float).reshape(-1)
    if array.shape != (3,):
        raise ValueError(f'{name} must have 3 elements, got shape {np.shape(values)}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{name} must be finite, got {array.tolist()}')
    return float(array[0]), float(array[1]), float(array[2])
