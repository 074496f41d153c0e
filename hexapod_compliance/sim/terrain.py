# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Ground under the feet: soil patches along the walking direction, contact force per foot.

A terrain is a sequence of patches ``(kind, start_x)``: from ``start_x`` (m, world x) on, the
ground is of that kind until the next patch. The ground's surface is the plane z = 0. Each foot
gets a :class:`FootContact` that turns the foot's penetration and velocity into the force the
ground applies: the normal force from the patch's soil model (:mod:`hexapod_compliance.sim.soil`)
and a tangential friction force from a stick-slip anchor (a stiff spring to the point of
touchdown that slides once the force reaches the friction cone), so feet can slip. A foot that
lifts off and lands elsewhere meets fresh soil.

Obstacles are hard blocks across the whole width, ``x_start:x_end:height`` (m): on top of a
block the ground is at its height (hard soil); its front and rear faces push a foot that runs
into them back along x, so a swing foot meets the force it must detect, and its edges push a
foot that meets them out along the line from the edge to the foot's centre.
"""

from dataclasses import dataclass
import math

from hexapod_compliance.sim.soil import ElasticSoil, PlasticSoil
import numpy as np

SOIL_KINDS = {
    'hard': lambda: ElasticSoil(1.0e5, damping=200.0),
    'soft': lambda: ElasticSoil(3.0e3, damping=20.0),
    'foam': lambda: ElasticSoil(4.0e2, damping=10.0),
    'sand': lambda: PlasticSoil(damping=20.0),
}
"""
Soil of each terrain kind: hard 100 kN/m; soft 3 kN/m; foam 400 N/m (the hexapod paper's soft
soil: a hexapod foot carrying a third of 48 N sinks 4 cm); dry sand (Bekker, plastic).
"""
FRICTION = {'hard': 0.8, 'soft': 0.9, 'foam': 0.9, 'sand': 0.6}
"""Coulomb friction coefficient of each kind."""
BLOCK_STIFFNESS = 1.0e5
"""Stiffness of a block's faces, N/m (as hard ground)."""


@dataclass(frozen=True)
class Block:
    """A hard block across the whole width: from ``x_start`` to ``x_end``, ``height`` tall (m)."""

    x_start: float
    x_end: float
    height: float

    def covers(self, x):
        """Tell whether world ``x`` (m) lies over the block's top."""
        return self.x_start <= x <= self.x_end

    def side_force(self, x, z, radius):
        """
        Return the force ``(f_x, f_z)`` (N) of the block's faces and edges on a foot at (x, z).

        The foot (a sphere of ``radius``) beside the block is pushed out of the block's cross
        section from its nearest point ``c`` (on a face, or the top edge):
        ``f = K (radius - d) (p - c) / d``, ``d = |p - c|``. Beside a face that is along x
        alone; at an edge it turns continuously from along x to up, so a foot coming down
        past the edge meets a force that rises from zero (a face that began at full
        penetration pushed a foot landing a few millimetres past the edge with hundreds of
        newtons at once). On top (the centre over the block) the ground's surface carries it.
        """
        if self.covers(x):
            return 0.0, 0.0
        edge_x = self.x_start if x < self.x_start else self.x_end
        dx, dz = x - edge_x, max(0.0, z - self.height)
        distance = math.hypot(dx, dz)
        if distance >= radius:
            return 0.0, 0.0
        push = BLOCK_STIFFNESS * (radius - distance)
        return push * dx / distance, push * dz / distance


def parse_obstacles(description):
    """
    Parse ``''`` or ``'0.45:0.55:0.02,1.2:1.3:0.01'`` into a list of :class:`Block`.

    Raises :class:`ValueError` naming the bad part.
    """
    blocks = []
    for part in filter(None, (p.strip() for p in str(description).split(','))):
        try:
            x_start, x_end, height = (float(v) for v in part.split(':'))
        except ValueError:
            raise ValueError(f'obstacle {part!r} is not x_start:x_end:height (m)') from None
        if not (math.isfinite(x_start) and math.isfinite(x_end) and x_start < x_end):
            raise ValueError(f'obstacle {part!r}: x_start must be below x_end')
        if not (math.isfinite(height) and 0.0 < height <= 0.2):
            raise ValueError(f'obstacle {part!r}: height must lie in (0, 0.2] m')
        blocks.append(Block(x_start, x_end, height))
    return blocks


def parse_terrain(description):
    """
    Parse ``'sand'`` or ``'sand:0,hard:0.6,soft:1.2'`` into a list of ``(kind, start_x)``.

    Raises :class:`ValueError` naming the bad part.
    """
    patches = []
    for part in str(description).split(','):
        kind, _, start = part.strip().partition(':')
        if kind not in SOIL_KINDS:
            raise ValueError(f'unknown terrain kind {kind!r}; kinds are {sorted(SOIL_KINDS)}')
        try:
            start_x = float(start) if start else (-math.inf if not patches else None)
        except ValueError:
            raise ValueError(f'bad start position in terrain part {part!r}') from None
        if start_x is None:
            raise ValueError(f'terrain part {part!r} needs a start position (kind:x)')
        if patches and start_x <= patches[-1][1]:
            raise ValueError('terrain patches must start at increasing x')
        patches.append((kind, start_x))
    patches[0] = (patches[0][0], -math.inf)
    return patches


class Terrain:
    """Soil patches along x and hard blocks on them (see module docstring)."""

    def __init__(self, patches, obstacles=()):
        self.patches = parse_terrain(patches) if isinstance(patches, str) else list(patches)
        self.blocks = parse_obstacles(obstacles) if isinstance(obstacles, str) \
            else list(obstacles)

    def block_at(self, x):
        """Return the :class:`Block` whose top lies over world ``x``, or None."""
        if not self.blocks:                 # most terrains: no search on every foot, every step
            return None
        return next((block for block in self.blocks if block.covers(x)), None)

    def kind_at(self, x):
        """Return the terrain kind at world ``x`` (m): ``hard`` on a block."""
        if self.block_at(x) is not None:
            return 'hard'
        kind = self.patches[0][0]
        for patch_kind, start in self.patches:
            if x >= start:
                kind = patch_kind
        return kind

    def surface_height(self, x):
        """Return the height (m) of the ground's surface at world ``x``."""
        block = self.block_at(x)
        return 0.0 if block is None else block.height

    def side_force(self, x, z, radius):
        """Return the force ``(f_x, f_z)`` (N) of all blocks' faces and edges on a foot."""
        if not self.blocks:
            return 0.0, 0.0
        forces = [block.side_force(x, z, radius) for block in self.blocks]
        return sum(f[0] for f in forces), sum(f[1] for f in forces)

    def contact(self, foot_radius):
        """Return a new :class:`FootContact` for a foot of ``foot_radius`` (m)."""
        return FootContact(self, foot_radius)


class FootContact:
    """
    Force of the ground on one foot.

    The foot is a sphere; its penetration is ``radius - z_centre``. Tangential force from an
    anchor spring ``k_t`` with damping ``c_t``, limited to ``mu F_n`` (the anchor slides then).
    """

    def __init__(self, terrain, foot_radius, tangential_stiffness=2.0e4,
                 tangential_damping=50.0):
        self.terrain = terrain
        self.radius = float(foot_radius)
        self.tangential_stiffness = float(tangential_stiffness)
        self.tangential_damping = float(tangential_damping)
        self.soil = None
        self.kind = None
        self.anchor = None
        self.footprint = None
        self.slip = 0.0
        """Distance (m) the anchor has slid since creation: the foot's slip."""
        self.penetration = 0.0

    def force(self, position, velocity):
        """Compute the ground's force on a foot at ``position``: N, world frame."""
        x, y, z = (float(v) for v in position)
        side_x, side_z = self.terrain.side_force(x, z, self.radius)
        penetration = self.radius - (z - self.terrain.surface_height(x))
        self.penetration = penetration
        if self.footprint is None or (penetration <= 0.0 and math.hypot(
                x - self.footprint[0], y - self.footprint[1]) > self.radius):
            self._new_footprint((x, y))
        normal = self.soil.reaction(penetration, -velocity[2]) if penetration > 0.0 else 0.0
        if normal <= 0.0:
            self.anchor = None
            return np.array([side_x, 0.0, side_z])
        if self.anchor is None:
            self.anchor = (x, y)
        # Python floats, not numpy: two-vectors a thousand times a second per foot.
        tangential_x = -self.tangential_stiffness * (x - self.anchor[0]) \
            - self.tangential_damping * float(velocity[0])
        tangential_y = -self.tangential_stiffness * (y - self.anchor[1]) \
            - self.tangential_damping * float(velocity[1])
        limit = FRICTION[self.kind] * normal
        magnitude = math.hypot(tangential_x, tangential_y)
        if magnitude > limit:
            tangential_x, tangential_y = (tangential_x * limit / magnitude,
                                          tangential_y * limit / magnitude)
            new_anchor = (x + tangential_x / self.tangential_stiffness,
                          y + tangential_y / self.tangential_stiffness)
            self.slip += math.hypot(new_anchor[0] - self.anchor[0],
                                    new_anchor[1] - self.anchor[1])
            self.anchor = new_anchor
        return np.array([tangential_x + side_x, tangential_y, normal + side_z])

    def _new_footprint(self, horizontal):
        self.footprint = horizontal
        self.kind = self.terrain.kind_at(horizontal[0])
        self.soil = SOIL_KINDS[self.kind]()
        self.anchor = None
