# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""insertion_teleop in a pseudo-terminal, with real key presses, driving body_accommodation."""

import os
import pty
import select
import signal
import subprocess
import sys
import termios

from conftest import fresh_ros_domain
from geometry_msgs.msg import Twist, WrenchStamped
from hexapod_compliance.control.insertion import Phase
from hexapod_compliance.dds_environment import local_environment
from hexapod_compliance.nodes.insertion_teleop import KEY_BINDINGS, key_help
from hexapod_compliance.nodes.messages import wrench_message
import pytest
from rclpy.parameter import Parameter

pytestmark = pytest.mark.graph


class Terminal:
    """The teleop process on a pty; what it prints is collected while the graph spins."""

    def __init__(self, nudge_s=0.3):
        self.master, self.slave = pty.openpty()
        self.attributes = termios.tcgetattr(self.slave)
        self.process = subprocess.Popen(
            [sys.executable, '-m', 'hexapod_compliance.nodes.insertion_teleop', '--ros-args',
             '-p', f'nudge_s:={nudge_s}'],
            stdin=self.slave, stdout=self.slave, stderr=self.slave,
            env=local_environment())
        self.screen = ''

    def read(self):
        while select.select([self.master], [], [], 0.0)[0]:
            try:
                self.screen += os.read(self.master, 4096).decode(errors='replace')
            except OSError:
                return

    def press(self, key):
        os.write(self.master, key.encode())

    def close(self):
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        os.close(self.master)
        os.close(self.slave)


@pytest.fixture
def teleop():
    fresh_ros_domain()
    import rclpy
    from hexapod_compliance.nodes.body_accommodation import BodyAccommodationNode
    from ros_graph import Graph, Probe
    rclpy.init()
    node = BodyAccommodationNode(parameter_overrides=[
        Parameter('robot', value='hexapod'), Parameter('source', value='tool'),
        Parameter('gains', value=[0.0008, 0.002, 0.002]),
        Parameter('programmed_force', value=[-25.0, 0.0, 0.0])])
    probe = Probe('teleop_probe')
    commands = []
    probe.node.create_subscription(Twist, '/cmd_vel', commands.append, 100)
    tool = probe.node.create_publisher(WrenchStamped, '/tool/wrench', 10)
    graph = Graph(node, probe.node)
    terminal = Terminal()

    def spin_until(condition, timeout=10.0):
        def step():
            terminal.read()
            tool.publish(wrench_message(probe.node.get_clock().now().to_msg(), 'tool',
                                        (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
        return graph.spin_until(condition, timeout, every=step)

    assert spin_until(lambda: 'insertion_teleop: keys' in terminal.screen and
                      probe.node.count_publishers('/cmd_vel') > 0 and
                      node.count_clients('/insertion/start') > 0, 30.0), terminal.screen
    yield terminal, node, commands, spin_until
    terminal.close()
    graph.close()
    rclpy.try_shutdown()


def press_until(terminal, spin_until, key, condition):
    """Press ``key`` until ``condition()`` (a service may not be discovered the first time)."""
    for _ in range(5):
        terminal.press(key)
        if spin_until(condition, 3.0):
            return True
    return False


def test_keys_nudge_start_switch_abort_and_quit_with_a_zero_command(teleop):
    terminal, node, commands, spin_until = teleop
    assert 'switch the law' in terminal.screen and key_help() in terminal.screen.replace('\r', '')
    # Pressed again until the probe has matched the teleop's publisher (a loaded machine).
    assert press_until(terminal, spin_until, 'w', lambda: any(c.linear.x > 0.0 for c in commands))
    assert max(c.linear.x for c in commands) == pytest.approx(0.005)
    assert spin_until(lambda: commands[-1].linear.x == 0.0, 5.0)         # the nudge ends
    terminal.press('+')
    terminal.press('a')
    assert spin_until(lambda: any(c.linear.y > 0.0 for c in commands), 5.0)
    assert max(c.linear.y for c in commands) == pytest.approx(0.00625)
    assert press_until(terminal, spin_until, 'i', lambda: node.insertion.phase is Phase.APPROACH)
    assert press_until(terminal, spin_until, 'l',
                       lambda: node.insertion.parameters.law == 'linear')
    assert press_until(terminal, spin_until, 'x',
                       lambda: node.insertion.phase is Phase.BACKING_OFF)
    assert spin_until(lambda: 'abort: ok' in terminal.screen, 5.0)
    terminal.press('d')
    assert spin_until(lambda: commands[-1].linear.y < 0.0, 5.0)
    terminal.press('q')                                     # quit in the middle of a nudge
    assert spin_until(lambda: terminal.process.poll() is not None, 15.0)
    assert terminal.process.returncode == 0, terminal.screen
    spin_until(lambda: False, 0.3)
    last = commands[-1].linear
    assert (last.x, last.y, last.z) == (0.0, 0.0, 0.0)
    assert termios.tcgetattr(terminal.slave) == terminal.attributes   # echo and lines back


def test_ctrl_c_also_sends_zero_and_restores_the_terminal(teleop):
    terminal, _, commands, spin_until = teleop
    assert press_until(terminal, spin_until, 'r',
                       lambda: commands and commands[-1].linear.z > 0.0)
    terminal.process.send_signal(signal.SIGINT)
    assert spin_until(lambda: terminal.process.poll() is not None, 15.0)
    spin_until(lambda: False, 0.3)
    assert commands[-1].linear.z == 0.0
    assert termios.tcgetattr(terminal.slave) == terminal.attributes


def test_every_key_has_one_action():
    keys = [key for key, _, _, _ in KEY_BINDINGS]
    assert len(keys) == len(set(keys))
    assert {action for _, action, _, _ in KEY_BINDINGS} == {
        'start', 'abort', 'nudge', 'speed', 'law', 'stop', 'quit'}
