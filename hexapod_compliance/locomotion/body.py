# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Body geometry of the two robots: where each leg is mounted and how it stands.

Stance: the rig's legs hang below their mounts in the body's sagittal plane (root angle 0), the
feet straight under the mounts at the nominal body height; the hexapod's feet stand further out
(``spread``), for a wider support polygon. Frames follow REP-103
(``base_link``: x forward, y left, z up); mount positions are in ``base_link``.
"""

from dataclasses import dataclass

from hexapod_compliance.locomotion.kinematics import LegKinematics
import numpy as np

RIG_LEGS = ('front', 'rear')
HEXAPOD_LEGS = ('lf', 'lm', 'lr', 'rf', 'rm', 'rr')
JOINT_SUFFIXES = ('root', 'hip', 'knee')
FOOT_RADIUS = 0.015
"""Radius of the semi-round foot, m; the kinematic foot point is its centre."""
TUBE_LENGTH = 0.2
"""Length of the tube from its sensor to its tip, m."""
TUBE_RADIUS = 0.03
"""Outer radius of the tube, m (hexapod paper: 60 mm)."""


def joint_names(leg):
    """Return the joint names of ``leg`` in chain order: root, hip, knee."""
    return tuple(f'{leg}_{suffix}' for suffix in JOINT_SUFFIXES)


@dataclass(frozen=True)
class LegMount:
    """One leg: its name, mount position in ``base_link`` (m) and kinematics."""

    name: str
    mount: np.ndarray
    kinematics: LegKinematics
    spread: float = 0.0
    """Sideways offset (m, base_link y) of the nominal foot from below the mount."""

    def foot_in_body(self, joints):
        """Return the foot position in ``base_link`` (m) for the leg's joint angles (rad)."""
        return self.mount + self.kinematics.forward(joints)

    def body_to_leg(self, point_in_body):
        """Express a ``base_link`` point (m) in this leg's mount frame (origin at the root)."""
        return np.asarray(point_in_body, dtype=float) - self.mount


@dataclass(frozen=True)
class BodyGeometry:
    """
    A robot's legs and its nominal stance.

    Attributes
    ----------
    robot : str
        ``rig`` or ``hexapod``.
    legs : tuple of LegMount
    nominal_height : float
        Distance from the mount down to the foot centre in the nominal stance (m).
    foot_radius : float
        The mount stands ``nominal_height + foot_radius`` above flat ground (m).
    on_rails : bool
        The body moves along x and z only (the rig's carriage on its rails): it can neither
        move sideways nor turn.

    """

    robot: str
    legs: tuple
    nominal_height: float
    foot_radius: float = FOOT_RADIUS
    on_rails: bool = False

    @property
    def leg_names(self):
        """Return the leg names in order."""
        return tuple(leg.name for leg in self.legs)

    def leg(self, name):
        """Return the :class:`LegMount` called ``name``; :class:`KeyError` lists valid names."""
        for leg in self.legs:
            if leg.name == name:
                return leg
        raise KeyError(f'{self.robot} has no leg {name!r}; legs are {self.leg_names}')

    def nominal_foot(self, name, height=None):
        """Return leg ``name``'s nominal foot position in ``base_link`` (m): below its mount."""
        leg = self.leg(name)
        h = self.nominal_height if height is None else float(height)
        return leg.mount + np.array([0.0, leg.spread, -h])


def rig_geometry(nominal_height=0.2, leg_spacing=0.3):
    """
    Build the two-leg test rig: ``front`` and ``rear`` legs in one sagittal plane.

    ``leg_spacing`` (m) is the distance between the two mounts along x.
    """
    half = leg_spacing / 2.0
    legs = (
        LegMount('front', np.array([half, 0.0, 0.0]), LegKinematics(side=1)),
        LegMount('rear', np.array([-half, 0.0, 0.0]), LegKinematics(side=1)),
    )
    return BodyGeometry('rig', legs, float(nominal_height), on_rails=True)


def hexapod_geometry(nominal_height=0.2, leg_pitch=0.2, half_width=0.1, spread=0.1):
    """
    Build the six-legged robot: three legs a side, ``leg_pitch`` (m) apart.

    Mounts are ``half_width`` (m) off the centre line; right legs are mirror images (``side=-1``)
    so that a positive root angle is always outward. The feet stand ``spread`` (m) outside
    their mounts (root angle about 27 deg at 0.2 m): a support polygon twice as wide as the
    body resists roll four times as well on soft soil.
    """
    legs = []
    for prefix, y, side in (('l', half_width, 1), ('r', -half_width, -1)):
        for suffix, x in (('f', leg_pitch), ('m', 0.0), ('r', -leg_pitch)):
            legs.append(LegMount(prefix + suffix, np.array([x, y, 0.0]), LegKinematics(side=side),
                                 spread=side * spread))
    return BodyGeometry('hexapod', tuple(legs), float(nominal_height))


def geometry_for(robot, **kwargs):
    """Build the body geometry of ``robot`` (``rig`` or ``hexapod``)."""
    builders = {'rig': rig_geometry, 'hexapod': hexapod_geometry}
    if robot not in builders:
        raise ValueError(f'robot must be one of {sorted(builders)}, got {robot!r}')
    return builders[robot](**kwargs)
