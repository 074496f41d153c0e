# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The URDFs: generated from the kinematics, valid, loadable, matching the Python FK."""

from hexapod_compliance.locomotion.body import hexapod_geometry, rig_geometry
from hexapod_compliance.resources import resource_path
from hexapod_compliance.sim.models import MODELS
import numpy as np
import pybullet
import pytest
from urdf_parser_py.urdf import URDF


@pytest.mark.parametrize('name', sorted(MODELS))
def test_committed_urdf_equals_the_generator(name):
    assert resource_path(f'urdf/{name}').read_text() == MODELS[name](), \
        'run: python -m hexapod_compliance.sim.models'


@pytest.mark.parametrize('name', sorted(MODELS))
def test_urdf_parses_as_a_tree(name):
    robot = URDF.from_xml_string(MODELS[name]().encode())
    children = [joint.child for joint in robot.joints]
    assert len(children) == len(set(children)) == len(robot.links) - 1
    for joint in robot.joints:
        if joint.type == 'revolute':
            assert joint.limit.lower < joint.limit.upper


@pytest.mark.parametrize('name, geometry, base_joint', [
    ('rig.urdf', rig_geometry(), 'rail_z'), ('hexapod.urdf', hexapod_geometry(), None)])
def test_every_foot_in_pybullet_matches_the_body_geometry(name, geometry, base_joint):
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(resource_path(f'urdf/{name}')), useFixedBase=True,
                                 physicsClientId=client)
        index = {pybullet.getJointInfo(body, i, physicsClientId=client)[1].decode(): i
                 for i in range(pybullet.getNumJoints(body, physicsClientId=client))}
        q = [0.3, 2.0, 1.7]
        for leg in geometry.legs:
            for suffix, angle in zip(('root', 'hip', 'knee'), q):
                pybullet.resetJointState(body, index[f'{leg.name}_{suffix}'], angle,
                                         physicsClientId=client)
        origin = np.zeros(3) if base_joint is None else np.array(
            pybullet.getLinkState(body, index[base_joint], physicsClientId=client)[4])
        for leg in geometry.legs:
            foot = pybullet.getLinkState(body, index[f'{leg.name}_foot_joint'],
                                         computeForwardKinematics=True,
                                         physicsClientId=client)[4]
            np.testing.assert_allclose(np.array(foot) - origin, leg.foot_in_body(q), atol=1e-6)
    finally:
        pybullet.disconnect(client)
