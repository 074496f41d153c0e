# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The leg URDF loads in PyBullet and agrees with the Python kinematics."""

from hexapod_compliance.locomotion.kinematics import JOINT_LIMITS, LegKinematics
from hexapod_compliance.resources import resource_path
from hypothesis import given, settings, strategies as st
import numpy as np
from numpy.testing import assert_allclose
import pybullet
import pytest


@pytest.fixture(scope='module')
def leg_in_pybullet():
    client = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(str(resource_path('urdf/leg.urdf')), useFixedBase=True,
                             physicsClientId=client)
    joints = {pybullet.getJointInfo(body, i, physicsClientId=client)[1].decode(): i
              for i in range(pybullet.getNumJoints(body, physicsClientId=client))}
    yield client, body, joints
    pybullet.disconnect(client)


def test_joint_limits_match_the_kinematics(leg_in_pybullet):
    client, body, joints = leg_in_pybullet
    for row, name in enumerate(('leg_root', 'leg_hip', 'leg_knee')):
        info = pybullet.getJointInfo(body, joints[name], physicsClientId=client)
        assert_allclose(info[8:10], JOINT_LIMITS[row], atol=1e-6)


@settings(max_examples=50, deadline=None)
@given(st.tuples(*(st.floats(float(lo), float(hi)) for lo, hi in JOINT_LIMITS)))
def test_foot_position_equals_forward_kinematics(leg_in_pybullet, joints):
    client, body, index = leg_in_pybullet
    for name, angle in zip(('leg_root', 'leg_hip', 'leg_knee'), joints):
        pybullet.resetJointState(body, index[name], angle, physicsClientId=client)
    foot = pybullet.getLinkState(body, index['leg_foot_joint'], computeForwardKinematics=True,
                                 physicsClientId=client)[4]
    assert_allclose(np.array(foot), LegKinematics().forward(joints), atol=1e-6)
