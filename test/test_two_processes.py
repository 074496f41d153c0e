# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
leg_driver and sim_hardware as separate processes over socketcand on 127.0.0.1.

Also the lost bus: the simulator (and with it the socketcand server) goes away and comes
back; the driver keeps running, reports it, reopens the bus and resumes.
"""

import math
import signal
import socket
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance.bringup import stop_processes
import numpy as np
import pytest
from ros_graph import Graph, joint_command, Probe
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

FRONT = 'leg_driver: front board'
BUS = 'leg_driver: CAN bus'
POWERED = ('ENABLED', 'HOLDING')


def free_port():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def node_process(module, *parameters):
    command = [sys.executable, '-m', f'hexapod_compliance.nodes.{module}', '--ros-args']
    for name, value in parameters:
        command += ['-p', f'{name}:={value}']
    return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)


def stop(process):
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


pytestmark = [pytest.mark.graph, pytest.mark.usefixtures('ros_in_a_domain_of_its_own')]


@pytest.mark.slow
def test_separate_processes_over_socketcand_and_a_bus_that_goes_away_and_returns():
    port = free_port()
    sim_parameters = [('can_interface', 'socketcand'), ('socketcand_port', port)]
    sim = node_process('sim_hardware', *sim_parameters)
    driver = node_process('leg_driver', ('can_interface', 'socketcand'),
                          ('socketcand_port', port), ('enable_on_start', 'true'),
                          ('bus_timeout_s', 1.0))
    probe = Probe('two_process_probe')
    probe.subscribe(JointState, '/joint_states')
    probe.subscribe(DiagnosticArray, '/diagnostics')
    graph = Graph(probe.node)
    publisher = probe.node.create_publisher(JointState, '/joint_command', 1)
    try:
        # Enabled, or already holding for want of setpoints: powered either way.
        assert graph.spin_until(lambda: probe.value(FRONT, 'state') in POWERED, 60.0), \
            sim.stderr.read() if sim.poll() is not None else 'no enabled board'
        start = np.array(probe.latest['/joint_states'].position[:3])
        target = start + np.radians([0.0, 4.0, -4.0])
        graph.spin_until(lambda: False, 1.5,
                         every=lambda: publisher.publish(joint_command('front', target)))
        moved = np.array(probe.latest['/joint_states'].position[:3])
        np.testing.assert_allclose(moved, target, atol=math.radians(1.0))

        stop(sim)                                           # the bus goes away
        assert graph.spin_until(lambda: probe.diagnostics()[BUS].level == b'\x02', 10.0)
        assert probe.diagnostics()[FRONT].level == b'\x02'
        assert driver.poll() is None, 'the driver must survive a lost bus'

        sim = node_process('sim_hardware', *sim_parameters)   # and comes back
        assert graph.spin_until(lambda: probe.diagnostics()[BUS].message == 'bus open' and
                                probe.value(FRONT, 'state') == 'DISABLED', 40.0)
        assert int(probe.value(BUS, 'reopens')) >= 1
        client = probe.node.create_client(SetBool, '/leg_driver/enable')
        assert client.wait_for_service(timeout_sec=5.0)
        future = client.call_async(SetBool.Request(data=True))
        assert graph.spin_until(future.done, 5.0) and future.result().success
        assert graph.spin_until(lambda: probe.value(FRONT, 'state') in POWERED, 5.0)
        graph.spin_until(lambda: False, 1.5,
                         every=lambda: publisher.publish(joint_command('front', target)))
        resumed = np.array(probe.latest['/joint_states'].position[:3])
        np.testing.assert_allclose(resumed, target, atol=math.radians(1.0))
    finally:
        graph.close()
        stop(sim)
        stop(driver)
    assert driver.returncode == 0, driver.stderr.read()


READER = """
import rclpy
from sensor_msgs.msg import JointState, MultiDOFJointState
rclpy.init()
node = rclpy.create_node('vanishing_reader')
for message_type, topic in ((JointState, '/joint_states'),
                            (MultiDOFJointState, '/feet/force/raw')):
    node.create_subscription(message_type, topic, lambda message: None, 10)
print('subscribed', flush=True)
rclpy.spin(node)
"""


def read_until(process, expected):
    """
    Read ``process``'s stdout up to the line ``expected``: ``(found, the lines before it)``.

    Fast DDS logs to stdout too: "RTPS_TRANSPORT_SHM Error ... open_and_lock_file failed" for a
    shared-memory port it cannot lock (it goes on over UDP) came before the reader's own line.
    """
    before = []
    for line in process.stdout:
        if line == expected:
            return True, before
        before.append(line)
    return False, before


@pytest.mark.slow
def test_nodes_stop_on_ctrl_c_after_their_readers_vanished():
    """Readers SIGKILLed mid-stream, then Ctrl-C: the driver and simulator stop in time."""
    port = free_port()
    sim = node_process('sim_hardware', ('can_interface', 'socketcand'), ('socketcand_port', port))
    driver = node_process('leg_driver', ('can_interface', 'socketcand'),
                          ('socketcand_port', port), ('enable_on_start', 'true'))
    probe = Probe('vanishing_readers_probe')
    probe.subscribe(JointState, '/joint_states')
    graph = Graph(probe.node)
    readers = []
    try:
        assert graph.spin_until(lambda: probe.counts.get('/joint_states', 0) > 50, 60.0)
        for _ in range(2):
            readers = [subprocess.Popen([sys.executable, '-c', READER], stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True) for _ in range(3)]
            started = [read_until(reader, 'subscribed\n') for reader in readers]
            if not all(found for found, _ in started):
                for reader in readers:
                    reader.kill()
                pytest.fail('a reader did not subscribe: ' + repr(
                    [(before, reader.wait(), reader.stderr.read()[-2000:])
                     for (_, before), reader in zip(started, readers)]))
            graph.spin_for(1.5)                          # matched and streaming
            for reader in readers:
                reader.kill()
                reader.wait()
        graph.spin_for(0.2)
        codes = stop_processes({'sim_hardware': sim, 'leg_driver': driver},
                               timeout=8.0)              # runner.SHUTDOWN_GRACE_S is 5 s
        assert codes == {'sim_hardware': 0, 'leg_driver': 0}, \
            (codes, driver.stderr.read(), sim.stderr.read())
    finally:
        for reader in readers:             # a failed check leaves none running
            reader.kill()
            reader.wait()
        graph.close()
        stop(sim)
        stop(driver)
