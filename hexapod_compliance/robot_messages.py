# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The whole-robot topics' messages (names: :mod:`hexapod_compliance.names`) read into per-leg values.

Each carries every leg a node serves in one message per cycle (a robot of six legs sent six
messages per topic per cycle, and the graph's cost was per message). The readers take any
object with the message's fields (an rclpy message or a deserialized rosbags one), so bags
are read without ROS.
"""

import numpy as np

FOOT_SUFFIX = '_foot'


def foot_name(leg):
    """Return the name of ``leg``'s foot in the whole-robot messages: ``<leg>_foot``."""
    return leg + FOOT_SUFFIX


def _legs_of_feet(message):
    names = list(message.joint_names)
    legs = [name[:-len(FOOT_SUFFIX)] if name.endswith(FOOT_SUFFIX) else None for name in names]
    if None in legs:
        raise ValueError(f'foot names must end in {FOOT_SUFFIX!r}, got {names}')
    return legs


def feet_wrenches(message):
    """
    Return ``{leg: [fx, fy, fz, mx, my, mz]}`` (N, N m) of a MultiDOFJointState of foot wrenches.

    Raises ValueError when the names and the wrenches do not pair up.
    """
    legs = _legs_of_feet(message)
    if len(message.wrench) != len(legs):
        raise ValueError(f'{len(legs)} feet named but {len(message.wrench)} wrenches given')
    return {leg: np.array([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])
            for leg, w in zip(legs, message.wrench)}


def feet_references(message):
    """
    Return ``{leg: (position, force)}`` (m, N: 3-vectors, base_link) of ``/feet/reference``.

    Raises ValueError when the names, the transforms and the wrenches do not pair up.
    """
    legs = _legs_of_feet(message)
    if not len(message.transforms) == len(message.wrench) == len(legs):
        raise ValueError(f'{len(legs)} feet named but {len(message.transforms)} positions and '
                         f'{len(message.wrench)} forces given')
    return {leg: (np.array([t.translation.x, t.translation.y, t.translation.z]),
                  np.array([w.force.x, w.force.y, w.force.z]))
            for leg, t, w in zip(legs, message.transforms, message.wrench)}


def impedance_rows(message):
    """
    Return ``{leg: row}`` of an ``/impedance/state`` message (a row per leg, see its layout).

    Raises ValueError when the layout does not describe the data.
    """
    dims = message.layout.dim
    if len(dims) != 2:
        raise ValueError(f'/impedance/state needs 2 dimensions (legs, values), got {len(dims)}')
    legs, width = dims[0].label.split(), dims[1].size
    if len(legs) != dims[0].size or len(message.data) != len(legs) * width:
        raise ValueError(f'/impedance/state layout ({dims[0].label!r} x {width}) does not fit '
                         f'{len(message.data)} values')
    data = np.asarray(message.data, dtype=float).reshape(len(legs), width)
    return dict(zip(legs, data))
