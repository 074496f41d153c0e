# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The PyBullet stand-in of the robot: physics, ground, and the leg boards on a CAN bus.

THIS IS A SIMULATOR. It answers on the bus like the real boards; never connect it to a bus
with real boards on it.

Each physics step (1 kHz by default): frames waiting on the bus are decoded and handed to the
boards; the servo law turns every board's joint targets into torques through the motor model;
each foot gets the force of the ground under it (:mod:`hexapod_compliance.sim.terrain`, applied
with ``applyExternalForce``: foot-ground collision is not used, so soil can sink plastically);
PyBullet steps; the boards send the frames that are due.

Until every board has been enabled once, the robot rests on its stand: the body and the joints
are held in the nominal stance (as a rig is held before its motors are powered), so a driver
that starts later finds the robot as it was placed.
"""

import math

import can
from hexapod_compliance.frames import cross, TOOL_AXIS, TOOL_ORIGIN
from hexapod_compliance.hardware import protocol
from hexapod_compliance.hardware.motor import JointServo
from hexapod_compliance.hardware.protocol import BoardState
from hexapod_compliance.locomotion.body import (
    FOOT_RADIUS, geometry_for, joint_names, TUBE_LENGTH, TUBE_RADIUS)
from hexapod_compliance.resources import resource_path
from hexapod_compliance.sim.boards import SimulatedBoard, SimulatedToolSensor
from hexapod_compliance.sim.funnel import Funnel
from hexapod_compliance.sim.terrain import Terrain
import numpy as np
import pybullet

GRAVITY = 9.81


def rotation_of(quaternion):
    """Return the rotation matrix (body -> world) of a PyBullet quaternion ``(x, y, z, w)``."""
    return np.array(pybullet.getMatrixFromQuaternion(quaternion)).reshape(3, 3)


class HardwareSimulation:
    """
    The simulated robot on a bus.

    Parameters
    ----------
    robot : {'rig', 'hexapod'}
    terrain : str or Terrain
        Soil patches, e.g. ``'sand'`` or ``'sand:0,hard:0.6,soft:1.2'``.
    obstacles : str
        Hard blocks on a terrain given as a string, e.g. ``'0.45:0.55:0.02'``
        (:func:`~hexapod_compliance.sim.terrain.parse_obstacles`).
    bus : can.BusABC or None
        The bus the boards answer on; None runs the physics without a bus (tests, benchmarks).
    physics_rate_hz : float
        PyBullet step rate.
    board_options : dict
        Keyword arguments for every :class:`~hexapod_compliance.sim.boards.SimulatedBoard`
        (rates); ``disturbances`` maps a leg name to its
        :class:`~hexapod_compliance.sim.boards.Disturbances`.
    gui : bool
        Open PyBullet's window instead of running headless.
    seed : int
        Seeds the boards' sensor noise (one stream per board).
    funnel_offset : array_like, shape (3,), or None
        The hexapod only: place the funnel's mouth this far (m, world) from the tube's tip as
        the robot stands at the start (x: the gap before the mouth; y, z: the hole's axis off
        the tube's), and put the tube's force sensor on the bus
        (:class:`~hexapod_compliance.sim.boards.SimulatedToolSensor`).

    """

    def __init__(self, robot='rig', terrain='hard', bus=None, physics_rate_hz=1000.0,
                 board_options=None, disturbances=None, gui=False, body_height=None, seed=0,
                 obstacles='', funnel_offset=None):
        self.robot = robot
        self.geometry = geometry_for(robot)
        self.terrain = terrain if isinstance(terrain, Terrain) else Terrain(terrain, obstacles)
        self.bus = bus
        self.dt = 1.0 / physics_rate_hz
        self.time = 0.0
        self.client = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
        self._call = lambda f, *a, **k: f(*a, physicsClientId=self.client, **k)
        self._call(pybullet.setGravity, 0.0, 0.0, -GRAVITY)
        self._call(pybullet.setTimeStep, self.dt)
        height = self.geometry.nominal_height + FOOT_RADIUS if body_height is None \
            else body_height
        fixed = robot == 'rig'
        start = [0.0, 0.0, 0.0 if fixed else height]
        self.body = self._call(pybullet.loadURDF, str(resource_path(f'urdf/{robot}.urdf')),
                               start, useFixedBase=fixed,
                               flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        self.joint_index = {}
        for index in range(self._call(pybullet.getNumJoints, self.body)):
            name = self._call(pybullet.getJointInfo, self.body, index)[1].decode()
            self.joint_index[name] = index
        self.leg_joints = {leg: [self.joint_index[j] for j in joint_names(leg)]
                           for leg in self.geometry.leg_names}
        self.foot_links = {leg: self.joint_index[f'{leg}_foot_joint']
                           for leg in self.geometry.leg_names}
        every = [self.joint_index[name] for name in self.joint_index
                 if self._call(pybullet.getJointInfo, self.body,
                               self.joint_index[name])[2] != pybullet.JOINT_FIXED]
        self._call(pybullet.setJointMotorControlArray, self.body, every,
                   pybullet.VELOCITY_CONTROL, forces=[0.0] * len(every))
        for link in range(-1, self._call(pybullet.getNumJoints, self.body)):
            self._call(pybullet.changeDynamics, self.body, link, linearDamping=0.0,
                       angularDamping=0.0, jointDamping=0.0)
        self._place_in_nominal_stance(height)
        self._stand_pose = {leg: self.joint_states_of(leg) for leg in self.geometry.leg_names}
        self._stand_base = self._call(pybullet.getBasePositionAndOrientation, self.body)
        self._stand_rails = {name: self._call(pybullet.getJointState, self.body,
                                              self.joint_index[name])[0]
                             for name in ('rail_x', 'rail_z') if name in self.joint_index}
        self._released = False
        self._terrain_drawn = False
        options = dict(board_options or {})
        disturbances = dict(disturbances or {})
        self.servo = JointServo()
        """The boards' servo law, stepped for all joints of the robot in one call."""
        self.boards = {leg: SimulatedBoard(node, self.geometry.leg(leg).kinematics.limits,
                                           disturbances=disturbances.get(leg),
                                           seed=1000 * int(seed) + node,
                                           **options)
                       for node, leg in enumerate(self.geometry.leg_names, start=1)}
        self.board_by_node = {board.node: board for board in self.boards.values()}
        self.contacts = {leg: self.terrain.contact(FOOT_RADIUS) for leg in self.geometry.leg_names}
        self.foot_wrench = {leg: np.zeros(5) for leg in self.geometry.leg_names}
        self.foot_positions = {leg: np.zeros(3) for leg in self.geometry.leg_names}
        """World position (m) of each foot centre at the last step."""
        self.rejected_frames = 0
        self.frames_sent = 0
        self._all_leg_joints = [j for leg in self.geometry.leg_names for j in self.leg_joints[leg]]
        self.funnel = None
        self.tool_sensor = None
        self.tool_wrench = np.zeros(6)
        """The tube's wrench in the tool frame at the last step (N, N m)."""
        self.tube_tip = np.zeros(3)
        """World position (m) of the centre of the tube's end at the last step."""
        if funnel_offset is not None:
            if robot != 'hexapod':
                raise ValueError('only the hexapod carries the tube')
            position, orientation = self._stand_base
            self.funnel = Funnel(mouth=self._tube_tip(position, rotation_of(orientation))
                                 + np.asarray(funnel_offset, dtype=float))
            self.tool_sensor = SimulatedToolSensor(
                rate_hz=float(options.get('force_rate_hz', 100.0)), seed=1000 * int(seed))
        self._foot_link_list = [self.foot_links[leg] for leg in self.geometry.leg_names]
        self._leg_names = self.geometry.leg_names

    @staticmethod
    def _tube_tip(position, rotation):
        return np.asarray(position) + rotation @ (TOOL_ORIGIN + TUBE_LENGTH * TOOL_AXIS)

    def _tube_contact(self, position, rotation, linear, angular):
        """Apply the funnel's force on the tube; keep the tool-frame wrench the sensor reads."""
        self.tube_tip = self._tube_tip(position, rotation)
        tip_velocity = linear + cross(angular, self.tube_tip - position)
        force, point = self.funnel.contact(self.tube_tip, TUBE_RADIUS, tip_velocity)
        if force.any():
            self._call(pybullet.applyExternalForce, self.body, -1, force.tolist(),
                       point.tolist(), pybullet.WORLD_FRAME)
        sensor = position + rotation @ TOOL_ORIGIN
        moment = cross(point - sensor, force)
        self.tool_wrench = np.concatenate((rotation.T @ force, rotation.T @ moment))

    def _place_in_nominal_stance(self, height):
        for leg in self.geometry.legs:
            target = leg.body_to_leg(self.geometry.nominal_foot(leg.name, height - FOOT_RADIUS))
            joints = leg.kinematics.inverse(target).joints
            for index, angle in zip(self.leg_joints[leg.name], joints):
                self._call(pybullet.resetJointState, self.body, index, float(angle), 0.0)
        if self.robot == 'rig':
            self._call(pybullet.resetJointState, self.body, self.joint_index['rail_z'], height)

    def close(self):
        """Disconnect from PyBullet."""
        if self.client is not None:
            pybullet.disconnect(self.client)
            self.client = None

    def joint_states_of(self, leg):
        """Return the joint positions (rad) of one leg."""
        return [self._call(pybullet.getJointState, self.body, index)[0]
                for index in self.leg_joints[leg]]

    def joint_states(self):
        """Return ``{leg: (positions, velocities)}`` (rad, rad/s)."""
        return self._by_leg(*self._joint_arrays())

    def _joint_arrays(self):
        """Return every leg joint's positions and velocities (rad, rad/s), leg after leg."""
        states = self._call(pybullet.getJointStates, self.body, self._all_leg_joints)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def _by_leg(self, positions, velocities):
        """Return ``{leg: (positions, velocities)}``: views of the robot's joint arrays."""
        return {leg: (positions[3 * i:3 * i + 3], velocities[3 * i:3 * i + 3])
                for i, leg in enumerate(self._leg_names)}

    def body_pose(self):
        """Return the body's position (m), quaternion (x, y, z, w) and twist in the world."""
        if self.robot == 'rig':
            x = self._call(pybullet.getJointState, self.body, self.joint_index['rail_x'])
            z = self._call(pybullet.getJointState, self.body, self.joint_index['rail_z'])
            return (np.array([x[0], 0.0, z[0]]), np.array([0.0, 0.0, 0.0, 1.0]),
                    np.array([x[1], 0.0, z[1]]), np.zeros(3))
        position, orientation = self._call(pybullet.getBasePositionAndOrientation, self.body)
        linear, angular = self._call(pybullet.getBaseVelocity, self.body)
        return np.array(position), np.array(orientation), np.array(linear), np.array(angular)

    def _deliver(self, frame, positions):
        try:
            message = protocol.decode(frame)
        except protocol.FrameError:
            self.rejected_frames += 1
            return
        if isinstance(message, protocol.CommandMessage) and message.node == protocol.BROADCAST:
            targets = list(self.boards.items())
        else:
            board = self.board_by_node.get(message.node)
            targets = [] if board is None else [(self._leg_of(board), board)]
        for leg, board in targets:
            board.receive(message, self.time, positions[leg][0])

    def _leg_of(self, board):
        return next(leg for leg, b in self.boards.items() if b is board)

    def _receive_frames(self, states):
        if self.bus is None:
            return
        while True:
            message = self.bus.recv(timeout=0.0)
            if message is None:
                return
            if message.is_error_frame or message.is_remote_frame or message.is_extended_id:
                self.rejected_frames += 1
                continue
            self._deliver(protocol.Frame(message.arbitration_id, bytes(message.data)), states)

    @property
    def on_stand(self):
        """Tell whether the robot still rests on its stand (not every board enabled yet)."""
        if self._released:
            return False
        self._released = all(board.state is BoardState.ENABLED
                             for board in self.boards.values())
        return not self._released

    def _hold_on_stand(self):
        for leg in self.geometry.legs:
            for index, angle in zip(self.leg_joints[leg.name], self._stand_pose[leg.name]):
                self._call(pybullet.resetJointState, self.body, index, float(angle), 0.0)
        self._call(pybullet.resetBasePositionAndOrientation, self.body, *self._stand_base)
        self._call(pybullet.resetBaseVelocity, self.body, [0.0] * 3, [0.0] * 3)
        for name in ('rail_x', 'rail_z'):
            if name in self.joint_index:
                self._call(pybullet.resetJointState, self.body, self.joint_index[name],
                           self._stand_rails[name], 0.0)

    def step(self):
        """Advance the simulation by one physics step."""
        if self.on_stand:
            self._hold_on_stand()
        positions, velocities = self._joint_arrays()
        states = self._by_leg(positions, velocities)
        self._receive_frames(states)
        self._call(pybullet.setJointMotorControlArray, self.body, self._all_leg_joints,
                   pybullet.TORQUE_CONTROL,
                   forces=self._servo_torques(positions, velocities))
        feet = self._call(pybullet.getLinkStates, self.body, self._foot_link_list,
                          computeLinkVelocity=1)
        position, orientation, linear, angular = self.body_pose()
        rotation = rotation_of(orientation)
        to_body = rotation.T
        if self.funnel is not None:
            self._tube_contact(position, rotation, linear, angular)
        for leg, state in zip(self._leg_names, feet):
            position, velocity = state[4], state[6]
            self.foot_positions[leg] = np.array(position)
            force = self.contacts[leg].force(position, velocity)
            listed = force.tolist()
            if any(listed):
                self._call(pybullet.applyExternalForce, self.body, self.foot_links[leg],
                           listed, position, pybullet.WORLD_FRAME)
            x, y, z = (to_body @ force).tolist()
            # Moment about the foot centre of a force at the sphere's lowest point.
            self.foot_wrench[leg] = np.array([x, y, z, FOOT_RADIUS * y, -FOOT_RADIUS * x])
        self._call(pybullet.stepSimulation)
        self.time += self.dt
        self._send_due_frames(states)

    def _servo_torques(self, positions, velocities):
        """Return every joint's torque (N m): one servo step for all boards' joints."""
        legs = self._leg_names
        targets = positions.copy()
        powered = np.zeros(positions.size, dtype=bool)
        for i, leg in enumerate(legs):
            target = self.boards[leg].servo_target(positions[3 * i:3 * i + 3], self.time)
            if target is not None:
                targets[3 * i:3 * i + 3], powered[3 * i:3 * i + 3] = target, True
        output = self.servo.step(targets, positions, velocities, powered)
        for leg, currents, power in zip(legs, output.current.reshape(-1, 3).tolist(),
                                        output.power.reshape(-1, 3).sum(axis=1).tolist()):
            self.boards[leg].account(currents, power, self.dt)
        return output.torque.tolist()

    def _send_due_frames(self, states):
        frames = []
        for leg, board in self.boards.items():
            positions, velocities = states[leg]
            frames += board.frames_due(self.time, positions, velocities, self.foot_wrench[leg])
        if self.tool_sensor is not None:
            frames += self.tool_sensor.frames_due(self.time, self.tool_wrench)
        for frame in frames:
            self.frames_sent += 1
            if self.bus is not None:
                self.bus.send(can.Message(arbitration_id=frame.arbitration_id,
                                          data=frame.data, is_extended_id=False))

    def run(self, seconds):
        """Advance the simulation by ``seconds`` of simulated time."""
        for _ in range(int(math.ceil(seconds / self.dt - 1e-9))):
            self.step()

    def render(self, width=640, height=360):
        """
        Return an RGB picture (height, width, 3) of the robot on its terrain.

        PyBullet's tiny renderer works headless. The soil patches are drawn the first time as
        flat coloured slabs (sand yellow, hard grey, soft green, foam blue), the blocks brown,
        the funnel as a grey surface; they have no collision.
        """
        if not self._terrain_drawn:
            self._draw_terrain()
        position = self.body_pose()[0]
        view = pybullet.computeViewMatrixFromYawPitchRoll(
            [float(position[0]), 0.0, 0.12], 0.9, 35.0, -20.0, 0.0, 2)
        projection = pybullet.computeProjectionMatrixFOV(50.0, width / height, 0.05, 10.0)
        image = self._call(pybullet.getCameraImage, width, height, view, projection,
                           renderer=pybullet.ER_TINY_RENDERER)
        return np.reshape(np.asarray(image[2], dtype=np.uint8), (height, width, 4))[:, :, :3]

    def _draw_terrain(self):
        colours = {'sand': [0.93, 0.82, 0.55, 1.0], 'hard': [0.55, 0.55, 0.58, 1.0],
                   'soft': [0.45, 0.7, 0.45, 1.0], 'foam': [0.35, 0.6, 0.75, 1.0]}
        patches = self.terrain.patches
        for index, (kind, start) in enumerate(patches):
            end = patches[index + 1][1] if index + 1 < len(patches) else 20.0
            start = max(start, -20.0)
            shape = self._call(pybullet.createVisualShape, pybullet.GEOM_BOX,
                               halfExtents=[(end - start) / 2.0, 1.0, 0.005],
                               rgbaColor=colours[kind])
            self._call(pybullet.createMultiBody, baseMass=0.0, baseVisualShapeIndex=shape,
                       basePosition=[(end + start) / 2.0, 0.0, -0.005])
        for block in self.terrain.blocks:
            shape = self._call(pybullet.createVisualShape, pybullet.GEOM_BOX,
                               halfExtents=[(block.x_end - block.x_start) / 2.0, 1.0,
                                            block.height / 2.0],
                               rgbaColor=[0.6, 0.35, 0.25, 1.0])
            self._call(pybullet.createMultiBody, baseMass=0.0, baseVisualShapeIndex=shape,
                       basePosition=[(block.x_end + block.x_start) / 2.0, 0.0,
                                     block.height / 2.0])
        if self.funnel is not None:
            vertices, indices = self.funnel.mesh()
            shape = self._call(pybullet.createVisualShape, pybullet.GEOM_MESH, vertices=vertices,
                               indices=indices, rgbaColor=[0.75, 0.75, 0.8, 1.0])
            self._call(pybullet.createMultiBody, baseMass=0.0, baseVisualShapeIndex=shape)
        self._terrain_drawn = True

    def energy_j(self):
        """Return the electrical energy drawn by all boards so far (J)."""
        return sum(board.energy_j for board in self.boards.values())
