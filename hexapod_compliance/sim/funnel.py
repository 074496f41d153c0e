# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The hole the tube goes into: a plate with a funnel-shaped mouth narrowing into a bore.

Hexapod paper: a 60 mm tube, a 65 mm hole at the end of a funnel 110 mm deep (the mouth here is
165 mm across: the cone's half angle is 24.4 deg). The funnel's axis is the world x axis through
``mouth`` (the centre of the mouth in the plate's face); along it the inner wall's radius falls
linearly from ``mouth_radius`` to ``hole_radius`` over ``depth``, then the bore keeps
``hole_radius`` for ``bore_length``. Around the mouth the plate's face stands square to the
axis out to ``plate_radius``.

The contact is computed, not left to PyBullet's collision (as for the feet): the tube's rim is
taken as a circle square to the funnel's axis (the body tilts well under a degree), so the
point of the rim farthest from the axis is the one that meets the wall. Its penetration into
the object (the plate's face, the cone or the bore, whichever is nearest) gives the normal
force ``k d + c d'`` along the surface normal, and regularised Coulomb friction opposes its
sliding. A tube whose rim misses the plate altogether meets nothing.
"""

from dataclasses import dataclass, field
import math

import numpy as np

AXIS = np.array([1.0, 0.0, 0.0])
"""The funnel's axis in the world: the hole opens towards -x (the robot stands in front)."""
SLIP_SPEED = 0.002
"""Sliding speed (m/s) below which friction grows linearly from zero (regularised Coulomb)."""


@dataclass(frozen=True)
class Funnel:
    """The plate, funnel and bore (see module docstring); lengths in m, world frame."""

    mouth: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mouth_radius: float = 0.0825
    hole_radius: float = 0.0325
    depth: float = 0.11
    bore_length: float = 0.1
    plate_radius: float = 0.25
    stiffness: float = 1.0e4
    """Contact stiffness of the wall (with the sensor's and the mounting's compliance), N/m."""
    damping: float = 30.0
    """Contact damping, N s/m."""
    friction: float = 0.2

    @property
    def half_angle(self):
        """Angle (rad) between the cone's wall and the axis."""
        return math.atan2(self.mouth_radius - self.hole_radius, self.depth)

    def wall_radius(self, s):
        """Return the inner wall's radius (m) at ``s`` (m) past the mouth along the axis."""
        if s <= self.depth:
            return self.mouth_radius - s * math.tan(self.half_angle)
        return self.hole_radius

    def _penetration(self, s, radius, outward):
        """Return ``(depth, normal)`` of the rim point at (s, radius), or None if it is free."""
        if s < 0.0 or s > self.depth + self.bore_length or radius > self.plate_radius or \
                radius <= self.wall_radius(s):
            return None
        alpha = self.half_angle
        candidates = []
        if radius > self.mouth_radius:
            candidates.append((s, -AXIS))
        if s <= self.depth:
            candidates.append(((radius - self.wall_radius(s)) * math.cos(alpha),
                               -math.sin(alpha) * AXIS - math.cos(alpha) * outward))
        else:
            candidates.append((radius - self.hole_radius, -outward))
        return min(candidates, key=lambda c: c[0])

    def contact(self, tip, tube_radius, velocity):
        """
        Return ``(force, point)``: the wall's force on the tube (N) and where it acts (m).

        ``tip`` is the centre of the tube's end (m), ``velocity`` that point's velocity (m/s),
        both in the world; force zero (and point ``tip``) when nothing touches.
        """
        offset = np.asarray(tip, dtype=float) - self.mouth
        s = float(np.dot(offset, AXIS))
        radial = offset - s * AXIS
        distance = float(np.linalg.norm(radial))
        outward = radial / distance if distance > 1e-9 else np.array([0.0, 0.0, 1.0])
        radius = distance + tube_radius
        touch = self._penetration(s, radius, outward)
        if touch is None:
            return np.zeros(3), np.asarray(tip, dtype=float)
        depth, normal = touch
        v = np.asarray(velocity, dtype=float)
        normal_force = max(0.0, self.stiffness * depth - self.damping * float(np.dot(v, normal)))
        sliding = v - float(np.dot(v, normal)) * normal
        speed = float(np.linalg.norm(sliding))
        friction = -self.friction * normal_force * sliding / max(speed, SLIP_SPEED)
        point = self.mouth + s * AXIS + radius * outward
        return normal_force * normal + friction, point

    def mesh(self, segments=48):
        """
        Return ``(vertices, indices)`` of the inner surface, for drawing (world, m).

        Rings along the axis: the plate's outer edge and the mouth in its face, the cone down
        to the hole, the bore's end; ``indices`` are triangles (both sides: no culling).
        """
        profile = [(0.0, self.plate_radius), (0.0, self.mouth_radius),
                   (self.depth, self.hole_radius), (self.depth + self.bore_length,
                                                    self.hole_radius)]
        angles = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
        vertices = [self.mouth + s * AXIS + r * np.array([0.0, math.cos(a), math.sin(a)])
                    for s, r in profile for a in angles]
        indices = []
        for ring in range(len(profile) - 1):
            for k in range(segments):
                a, b = ring * segments + k, ring * segments + (k + 1) % segments
                c, d = a + segments, b + segments
                indices += [a, b, c, b, d, c, a, c, b, b, c, d]
        return [v.tolist() for v in vertices], indices

    def holds(self, tip, tube_radius, depth):
        """Tell whether the tube's end is at least ``depth`` (m) into the bore, inside it."""
        offset = np.asarray(tip, dtype=float) - self.mouth
        s = float(np.dot(offset, AXIS))
        distance = float(np.linalg.norm(offset - s * AXIS))
        return s >= self.depth + depth and distance + tube_radius <= self.hole_radius + 1e-3
