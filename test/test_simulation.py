# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The PyBullet stand-in: stance forces, boards on a real python-can bus, disturbances."""

import itertools
import math

import can
from hexapod_compliance.hardware import protocol
from hexapod_compliance.hardware.protocol import BoardState, Command, Fault
from hexapod_compliance.sim.boards import Disturbances, parse_fault
from hexapod_compliance.sim.simulation import GRAVITY, HardwareSimulation
import numpy as np
import pybullet
import pytest

channels = (f'test-sim-{i}' for i in itertools.count())


def enable_all(sim):
    states = sim.joint_states()
    for leg, board in sim.boards.items():
        board.receive(protocol.CommandMessage(board.node, Command.ENABLE), sim.time,
                      states[leg][0])


def total_mass(sim):
    return sum(pybullet.getDynamicsInfo(sim.body, link, physicsClientId=sim.client)[0]
               for link in range(-1, pybullet.getNumJoints(sim.body, physicsClientId=sim.client)))


@pytest.fixture
def rig():
    sim = HardwareSimulation('rig', 'hard')
    yield sim
    sim.close()


@pytest.fixture
def rig_on_bus():
    """Yield the rig answering on a virtual bus, and the driver's end of that bus."""
    channel = next(channels)
    driver_side = can.Bus(interface='virtual', channel=channel)
    board_side = can.Bus(interface='virtual', channel=channel)
    sim = HardwareSimulation('rig', 'hard', bus=board_side)
    yield sim, driver_side
    sim.close()
    driver_side.shutdown()
    board_side.shutdown()


def send(bus, frame):
    bus.send(can.Message(arbitration_id=frame.arbitration_id, data=frame.data,
                         is_extended_id=False))


def test_rig_in_double_support_on_hard_ground_carries_half_the_weight_per_foot(rig):
    enable_all(rig)
    rig.run(1.5)
    weight = total_mass(rig) * GRAVITY
    assert weight == pytest.approx(24.0, rel=0.01)                  # the rig paper's body
    for leg in ('front', 'rear'):
        assert rig.foot_wrench[leg][2] == pytest.approx(weight / 2, rel=0.05)
    position, *_ = rig.body_pose()
    assert position[2] == pytest.approx(0.215, abs=0.005)              # mount height
    assert rig.energy_j() > 0.0


def test_hexapod_feet_carry_the_whole_weight():
    sim = HardwareSimulation('hexapod', 'hard')
    try:
        enable_all(sim)
        sim.run(1.5)
        weight = total_mass(sim) * GRAVITY
        position, *_ = sim.body_pose()
        forces = [sim.foot_wrench[leg][2] for leg in sim.geometry.leg_names]
        assert sum(forces) == pytest.approx(weight, rel=0.03)
        assert position[2] > 0.18
    finally:
        sim.close()


def test_the_rig_rests_on_its_stand_until_enabled_and_sags_when_disabled(rig):
    rig.run(0.5)                                                    # never enabled
    assert rig.on_stand
    position, *_ = rig.body_pose()
    assert position[2] == pytest.approx(0.215, abs=1e-4)
    enable_all(rig)
    rig.run(0.3)
    assert not rig.on_stand
    for board in rig.boards.values():
        board.receive(protocol.CommandMessage(board.node, Command.DISABLE), rig.time, None)
    rig.run(1.0)
    position, *_ = rig.body_pose()
    assert position[2] < 0.2


def test_boards_answer_on_a_python_can_bus(rig_on_bus):
    sim, driver_side = rig_on_bus
    send(driver_side, protocol.CommandMessage(0, Command.ENABLE).encode())
    target = (0.05, 2.35, 1.80)
    for k in range(1000):
        if k % 100 == 0:
            send(driver_side, protocol.JointSetpoint(1, target, 1 + k // 100).encode())
        sim.step()
    received = {}
    while (message := driver_side.recv(timeout=0.0)) is not None:
        decoded = protocol.decode(protocol.Frame(message.arbitration_id, bytes(message.data)))
        received[(type(decoded).__name__, decoded.node)] = decoded
    np.testing.assert_allclose(received[('JointPositions', 1)].values, target, atol=0.03)
    assert received[('Heartbeat', 1)].state is BoardState.ENABLED
    assert ('FootForce', 2) in received and ('MotorCurrents', 1) in received


def test_malformed_frames_on_the_bus_are_counted_and_ignored(rig_on_bus):
    sim, driver_side = rig_on_bus
    for identifier, data, extended in ((0x021, b'\x01', False), (0x7F0, bytes(8), False),
                                       (0x1234567, bytes(8), True)):
        driver_side.send(can.Message(arbitration_id=identifier, data=data,
                                     is_extended_id=extended))
    sim.step()
    assert sim.rejected_frames == 3
    assert all(b.state is BoardState.DISABLED for b in sim.boards.values())


def test_setpoint_timeout_holds_and_emergency_stop_cuts_power(rig):
    enable_all(rig)
    rig.run(0.6)
    board = rig.boards['front']
    assert board.state is BoardState.HOLDING and board.faults & Fault.SETPOINT_TIMEOUT
    board.receive(protocol.CommandMessage(1, Command.EMERGENCY_STOP), rig.time, None)
    board.receive(protocol.CommandMessage(1, Command.ENABLE), rig.time, None)
    assert board.state is BoardState.EMERGENCY_STOP                 # only a reset leaves it
    rig.run(0.1)
    assert all(c == 0.0 for c in board.currents)


def test_an_enable_starts_a_new_stream_of_setpoints(rig):
    """A restarted driver counts from zero: after its ENABLE the board follows it at once."""
    enable_all(rig)
    board = rig.boards['front']
    positions = rig.joint_states()['front'][0]
    board.receive(protocol.JointSetpoint(1, (0.0, 2.3, 1.9), 100), rig.time, positions)
    board.receive(protocol.JointSetpoint(1, (0.0, 2.3, 1.8), 3), rig.time, positions)
    assert board.rejected_frames == 1                  # 3 after 100: older, stale
    board.receive(protocol.CommandMessage(1, Command.ENABLE), rig.time, positions)
    board.receive(protocol.JointSetpoint(1, (0.0, 2.3, 1.8), 1), rig.time, positions)
    assert board.rejected_frames == 1
    np.testing.assert_allclose(board.target, (0.0, 2.3, 1.8))


def test_force_spikes_dropouts_heartbeat_stop_and_reset_are_scheduled():
    disturbances = Disturbances(force_spikes=[(0.2, 0.3, 35.0)], force_dropouts=[(0.5, 0.7)],
                                heartbeat_stops=[(0.8, math.inf)], resets=[0.9])
    board = HardwareSimulation('rig', 'hard', disturbances={'front': disturbances}).boards[
        'front']
    forces, heartbeats, _ = board_frames(board, 1.0)
    assert all(f == pytest.approx(35.0 if 0.2 <= t < 0.3 else 12.0, abs=0.01)
               for t, f in forces.items())
    assert any(0.2 <= t < 0.3 for t in forces)
    assert not any(0.5 <= t < 0.7 for t in forces)
    assert all(t < 0.8 for t, _ in heartbeats)
    assert board.faults & Fault.WATCHDOG_RESET and board.state is BoardState.DISABLED


def board_frames(board, seconds, wrench=lambda now: (0.0, 0.0, 12.0, 0.0, 0.0)):
    """Run a board alone for ``seconds``; return its forces, heartbeats and refused frames."""
    q = np.array([0.0, 2.3, 1.9])
    forces, heartbeats, refused = {}, [], []
    for k in range(round(seconds * 1000)):
        now = k * 0.001
        board.servo_target(q, now)                   # its resets and setpoint timeout
        for frame in board.frames_due(now, q, np.zeros(3), np.array(wrench(now))):
            try:
                message = protocol.decode(frame)
            except protocol.FrameError as error:
                refused.append((now, str(error)))
                continue
            if isinstance(message, protocol.FootForce):
                forces[round(now, 3)] = message.values[2]
            if isinstance(message, protocol.Heartbeat):
                heartbeats.append((now, message))
    return forces, heartbeats, refused


def test_faults_injected_at_run_time_start_now_and_end_after_their_duration():
    board = HardwareSimulation('rig', 'hard').boards['front']
    for text, now in (('front:invalid:0.1', 0.2), ('front:freeze:0.2', 0.4),
                      ('front:heartbeat:0.3', 0.7), ('front:reset:0', 1.2)):
        leg, apply = parse_fault(text, ('front', 'rear'), now)
        assert leg == 'front'
        apply(board.disturbances)
    forces, heartbeats, refused = board_frames(board, 1.5, lambda now: (0, 0, 10 + now, 0, 0))
    invalid = sorted({t for t, _ in refused})
    assert invalid[0] == pytest.approx(0.2, abs=0.002) and invalid[-1] < 0.3
    assert all('reserved value' in reason for _, reason in refused)
    sensor_fault = [t for t, m in heartbeats if m.faults & Fault.SENSOR]
    assert sensor_fault and all(0.2 <= t < 0.31 for t in sensor_fault)
    frozen = [f for t, f in forces.items() if 0.4 <= t < 0.6]
    assert len(frozen) > 10 and len(set(frozen)) == 1              # stuck on one value
    thawed = min(t for t in forces if t >= 0.6)
    assert forces[thawed] == pytest.approx(10.0 + thawed, abs=0.01)  # and back
    assert not any(0.7 <= t < 1.0 for t, _ in heartbeats)
    assert any(1.0 <= t < 1.2 for t, _ in heartbeats)              # the heartbeat returns
    after_reset = [m for t, m in heartbeats if t >= 1.2]
    assert after_reset[0].state is BoardState.DISABLED and after_reset[0].faults & \
        Fault.WATCHDOG_RESET


@pytest.mark.parametrize('text, reason', [
    ('middle:spike:1:35', 'with a leg of'), ('front:melt:1', 'a kind of'),
    ('front:spike:1', 'takes a value'), ('front:dropout:1:3', 'takes a value'),
    ('front:dropout:-1', '0..3600'), ('front:dropout:x', 'must be numbers'), ('', 'leg:kind')])
def test_a_malformed_fault_is_refused_saying_why(text, reason):
    with pytest.raises(ValueError, match=reason):
        parse_fault(text, ('front', 'rear'), 0.0)


def latched_board(cycle):
    """Return an enabled board alone with its feedback counter at ``cycle``, positions, time."""
    board = HardwareSimulation('rig', 'hard').boards['front']
    q = np.array([0.0, 2.3, 1.9])
    board.receive(protocol.CommandMessage(board.node, Command.ENABLE), 0.0, q)
    now = 0.0
    while board.cycle() != cycle:
        now += 0.001
        board.frames_due(now, q, np.zeros(3), np.zeros(5))
    return board, q, now


def run_cycles(board, q, now, cycles):
    """Step the board alone through ``cycles`` feedback cycles; return the time."""
    start = board.cycle()
    while (board.cycle() - start) % 256 < cycles:
        now += 0.001
        board.frames_due(now, q, np.zeros(3), np.zeros(5))
    return now


@pytest.mark.parametrize('cycle', [3, 126, 127])
def test_a_latched_setpoint_is_taken_at_its_board_cycle_and_a_late_one_on_arrival(cycle):
    board, q, now = latched_board(cycle)
    wanted = (0.1, 2.2, 1.8)
    board.receive(protocol.decode(protocol.JointSetpoint(
        board.node, wanted, 1, protocol.latch_status(cycle + 2)).encode()), now, q)
    now = run_cycles(board, q, now, 1)
    np.testing.assert_allclose(board.servo_target(q, now), q)          # not yet
    now = run_cycles(board, q, now, 1)
    np.testing.assert_allclose(board.servo_target(q, now), wanted, atol=1e-4)
    late = (0.2, 2.1, 1.7)                                              # its cycle has passed
    board.receive(protocol.decode(protocol.JointSetpoint(
        board.node, late, 2, protocol.latch_status(board.cycle() - 1)).encode()), now, q)
    np.testing.assert_allclose(board.servo_target(q, now), late, atol=1e-4)
    beyond = (0.3, 2.0, 1.6)                  # beyond the horizon: a restarted counter's
    board.receive(protocol.decode(protocol.JointSetpoint(
        board.node, beyond, 3,
        protocol.latch_status(board.cycle() + protocol.LATCH_HORIZON)).encode()), now, q)
    np.testing.assert_allclose(board.servo_target(q, now), beyond, atol=1e-4)


def test_a_command_drops_the_setpoints_still_waiting_for_their_cycle():
    board, q, now = latched_board(10)
    board.receive(protocol.decode(protocol.JointSetpoint(
        board.node, (0.1, 2.2, 1.8), 1, protocol.latch_status(12)).encode()), now, q)
    board.receive(protocol.CommandMessage(board.node, Command.HOLD), now, q)
    now = run_cycles(board, q, now, 3)
    assert board.state is BoardState.HOLDING
    np.testing.assert_allclose(board.servo_target(q, now), q)
