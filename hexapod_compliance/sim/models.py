# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
URDF models built from the body geometry and the leg's D-H table (the files in urdf/).

One generator for the single leg, the two-leg rig and the hexapod, so the models cannot drift
from :mod:`hexapod_compliance.locomotion.kinematics`. ``python -m hexapod_compliance.sim.models``
rewrites urdf/; a test checks the committed files equal what the generator gives.

Joint positions are the paper's angles: root about the body's x axis (mirrored for right legs),
hip about y, knee about y in a frame turned by -pi, so the URDF and the Python kinematics agree.
The rotor inertia reflected through the gear (``J N^2``) is added to each moving link's
inertia about its joint axis (and half of it about the other two, as a rotor disc has, so the
tensor stays physical): without it the light links and the stiff servo are unstable.
"""

from pathlib import Path
import sys
from xml.sax.saxutils import quoteattr

from hexapod_compliance.frames import TOOL_ORIGIN
from hexapod_compliance.hardware.motor import MotorParameters
from hexapod_compliance.locomotion.body import (
    FOOT_RADIUS, hexapod_geometry, rig_geometry, TUBE_LENGTH, TUBE_RADIUS)
from hexapod_compliance.locomotion.kinematics import JOINT_LIMITS, L2, L3

LINK_MASSES = {'coxa': 0.05, 'thigh': 0.15, 'shank': 0.1, 'foot': 0.02}
"""Leg link masses, kg (one leg: 0.32 kg)."""
RIG_BODY_MASS = 1.805
"""Rig body mass, kg: with two legs the rig weighs 24.0 N, as in the rig paper."""
TUBE_MASS = 0.05
"""Mass of the tube with its force sensor, kg (a thin-walled aluminium tube)."""
HEXAPOD_BODY_MASS = 3.0 - TUBE_MASS
"""Hexapod body mass, kg: with the tube the body weighs what it did without it."""
JOINT_EFFORT = 5.0
JOINT_VELOCITY = 7.0


def _inertial(mass, ixx, iyy, izz, xyz='0 0 0'):
    return (f'    <inertial>\n      <origin xyz="{xyz}" rpy="0 0 0"/>\n'
            f'      <mass value="{mass:.6g}"/>\n'
            f'      <inertia ixx="{ixx:.6g}" iyy="{iyy:.6g}" izz="{izz:.6g}" '
            'ixy="0" ixz="0" iyz="0"/>\n    </inertial>\n')


def _rod(mass, length, radius, rotor):
    """Give the inertial and visual of a rod along +x, plus the rotor inertia about y."""
    axial = 0.5 * mass * radius ** 2
    transverse = mass * (3 * radius ** 2 + length ** 2) / 12.0
    centre = f'{length / 2:.6g} 0 0'
    shape = f'<cylinder radius="{radius}" length="{length}"/>'
    return (_inertial(mass, axial + rotor / 2, transverse + rotor, transverse + rotor / 2, centre)
            + f'    <visual>\n      <origin xyz="{centre}" rpy="0 1.570796 0"/>\n'
              f'      <geometry>{shape}</geometry>\n    </visual>\n')


def _revolute(name, parent, child, xyz, rpy, axis, limits):
    return (f'  <joint name={quoteattr(name)} type="revolute">\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
            f'    <origin xyz="{xyz}" rpy="{rpy}"/>\n    <axis xyz="{axis}"/>\n'
            f'    <limit lower="{limits[0]:.6f}" upper="{limits[1]:.6f}" '
            f'effort="{JOINT_EFFORT}" velocity="{JOINT_VELOCITY}"/>\n'
            '    <dynamics damping="0" friction="0"/>\n  </joint>\n')


def leg_urdf(leg, parent, mount, side):
    """Return the URDF of leg ``leg`` on ``parent`` at ``mount`` (m); ``side`` is +1 or -1."""
    rotor = MotorParameters().reflected_inertia
    x, y, z = mount
    m = LINK_MASSES
    text = _revolute(f'{leg}_root', parent, f'{leg}_coxa', f'{x:.6g} {y:.6g} {z:.6g}', '0 0 0',
                     f'{side} 0 0', JOINT_LIMITS[0])
    text += f'  <link name="{leg}_coxa">\n' \
        + _inertial(m['coxa'], 1e-5 + rotor, 1e-5 + rotor / 2, 1e-5 + rotor / 2) + '  </link>\n'
    text += _revolute(f'{leg}_hip', f'{leg}_coxa', f'{leg}_thigh', '0 0 0', '0 0 0', '0 1 0',
                      JOINT_LIMITS[1])
    text += f'  <link name="{leg}_thigh">\n' + _rod(m['thigh'], L2, 0.01, rotor) + '  </link>\n'
    text += _revolute(f'{leg}_knee', f'{leg}_thigh', f'{leg}_shank', f'{L2} 0 0',
                      '0 -3.141593 0', '0 1 0', JOINT_LIMITS[2])
    text += f'  <link name="{leg}_shank">\n' + _rod(m['shank'], L3, 0.008, rotor) + '  </link>\n'
    text += (f'  <joint name="{leg}_foot_joint" type="fixed">\n'
             f'    <parent link="{leg}_shank"/>\n    <child link="{leg}_foot"/>\n'
             f'    <origin xyz="{L3} 0 0" rpy="0 0 0"/>\n  </joint>\n')
    foot_inertia = 0.4 * m['foot'] * FOOT_RADIUS ** 2
    sphere = f'<sphere radius="{FOOT_RADIUS}"/>'
    text += (f'  <link name="{leg}_foot">\n'
             + _inertial(m['foot'], foot_inertia, foot_inertia, foot_inertia)
             + f'    <visual><geometry>{sphere}</geometry></visual>\n'
             + f'    <collision><geometry>{sphere}</geometry></collision>\n  </link>\n')
    return text


def _box_link(name, mass, size):
    sx, sy, sz = size
    box = f'<box size="{sx} {sy} {sz}"/>'
    return (f'  <link name="{name}">\n'
            + _inertial(mass, mass * (sy ** 2 + sz ** 2) / 12, mass * (sx ** 2 + sz ** 2) / 12,
                        mass * (sx ** 2 + sy ** 2) / 12)
            + f'    <visual><geometry>{box}</geometry></visual>\n'
            + f'    <collision><geometry>{box}</geometry></collision>\n  </link>\n')


def _document(name, body):
    return (f'<?xml version="1.0"?>\n<!-- Generated by hexapod_compliance.sim.models: '
            f'edit the generator, not this file. -->\n<robot name="{name}">\n{body}</robot>\n')


def single_leg_urdf():
    """Build one leg on a fixed mount (``base_link``), joints ``leg_root/hip/knee``."""
    body = '  <link name="base_link">\n' + _inertial(0.5, 1e-3, 1e-3, 1e-3) + '  </link>\n'
    return _document('hexapod_compliance_leg', body + leg_urdf('leg', 'base_link', (0, 0, 0), 1))


def rig_urdf():
    """
    Build the two-leg test rig: the body on a horizontal (x) and a vertical (z) rail.

    ``rail_x`` and ``rail_z`` are prismatic joints whose positions are the rig's travel and
    body height; the legs ``front`` and ``rear`` hang from ``base_link``.
    """
    geometry = rig_geometry()
    body = ('  <link name="world"/>\n  <link name="rail_carriage">\n'
            + _inertial(1e-3, 1e-6, 1e-6, 1e-6) + '  </link>\n'
            '  <joint name="rail_x" type="prismatic">\n    <parent link="world"/>\n'
            '    <child link="rail_carriage"/>\n    <axis xyz="1 0 0"/>\n'
            '    <limit lower="-1.0" upper="5.0" effort="0" velocity="2.0"/>\n  </joint>\n'
            '  <joint name="rail_z" type="prismatic">\n    <parent link="rail_carriage"/>\n'
            '    <child link="base_link"/>\n    <axis xyz="0 0 1"/>\n'
            '    <limit lower="0.0" upper="0.5" effort="0" velocity="2.0"/>\n  </joint>\n')
    body += _box_link('base_link', RIG_BODY_MASS, (0.4, 0.12, 0.05))
    for leg in geometry.legs:
        body += leg_urdf(leg.name, 'base_link', leg.mount, int(leg.kinematics.side))
    return _document('hexapod_compliance_rig', body)


def tube_urdf(parent):
    """
    Return the tube on the body's front: the ``tool`` frame (its force sensor) and the tube.

    ``tool`` sits at TOOL_ORIGIN with base_link's axes; the tube runs along its +x for
    TUBE_LENGTH. Its contact with the hole is computed by :mod:`hexapod_compliance.sim.funnel`.
    """
    x, y, z = TOOL_ORIGIN
    mass, length, radius = TUBE_MASS, TUBE_LENGTH, TUBE_RADIUS
    transverse = mass * (6 * radius ** 2 + length ** 2) / 12.0     # thin-walled
    centre = f'{length / 2:.6g} 0 0'
    shape = f'<cylinder radius="{radius}" length="{length}"/>'
    return (f'  <joint name="tool_joint" type="fixed">\n    <parent link="{parent}"/>\n'
            f'    <child link="tool"/>\n    <origin xyz="{x:.6g} {y:.6g} {z:.6g}" rpy="0 0 0"/>\n'
            '  </joint>\n  <link name="tool">\n'
            + _inertial(mass, mass * radius ** 2, transverse, transverse, centre)
            + f'    <visual>\n      <origin xyz="{centre}" rpy="0 1.570796 0"/>\n'
              f'      <geometry>{shape}</geometry>\n    </visual>\n'
            + f'    <collision>\n      <origin xyz="{centre}" rpy="0 1.570796 0"/>\n'
              f'      <geometry>{shape}</geometry>\n    </collision>\n  </link>\n')


def hexapod_urdf():
    """Build the six-legged robot with a free-floating body and the tube on its front."""
    geometry = hexapod_geometry()
    body = _box_link('base_link', HEXAPOD_BODY_MASS, (0.5, 0.2, 0.06)) + tube_urdf('base_link')
    for leg in geometry.legs:
        body += leg_urdf(leg.name, 'base_link', leg.mount, int(leg.kinematics.side))
    return _document('hexapod_compliance_hexapod', body)


MODELS = {'leg.urdf': single_leg_urdf, 'rig.urdf': rig_urdf, 'hexapod.urdf': hexapod_urdf}


def write_models(directory):
    """Write every model into ``directory`` (the repository's urdf/)."""
    directory = Path(directory)
    for name, build in MODELS.items():
        (directory / name).write_text(build(), encoding='utf-8')


if __name__ == '__main__':
    write_models(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parents[2] / 'urdf')
