# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``insertion_teleop``: drive the tube insertion from a terminal's keyboard.

Keys (:data:`KEY_BINDINGS`, shown on screen): start and abort the insertion
(``/insertion/start``, ``/insertion/abort``), nudge the body along x, y, z, change the nudge
speed, switch ``body_accommodation``'s law (``normal_tangent`` <-> ``linear``), stop, quit. A
nudge publishes ``geometry_msgs/Twist`` on ``/cmd_vel`` (base_link) for ``nudge_s`` after the
key press (a held key repeats it), then one zero command; the gait adds it to the insertion's
velocity and limits the sum, so ``teleop_twist_keyboard`` or a joystick teleop on ``/cmd_vel``
drive the same task. The speed stays within ``max_speed_mps`` here too. While it runs it
sends ``/operator/heartbeat`` (std_msgs/Header, ``heartbeat_hz``): the robot holds an insertion
when it stops (its operator gone, the link down). On exit (``q``, Ctrl-C, SIGTERM) it always
sends a zero command and restores the terminal.
"""

import os
import select
import sys
import termios
import tty

from geometry_msgs.msg import Twist
from hexapod_compliance import names
from hexapod_compliance.control.insertion import LAWS
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.parameters import declare, handle_parameters, ParameterSpec
from hexapod_compliance.nodes.runner import run
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from std_msgs.msg import Header
from std_srvs.srv import Trigger

KEY_BINDINGS = (
    ('i', 'start', None, 'start the insertion'),
    ('x', 'abort', None, 'abort the insertion and back off'),
    ('w', 'nudge', (1.0, 0.0, 0.0), 'body forward (+x)'),
    ('s', 'nudge', (-1.0, 0.0, 0.0), 'body back (-x)'),
    ('a', 'nudge', (0.0, 1.0, 0.0), 'body left (+y)'),
    ('d', 'nudge', (0.0, -1.0, 0.0), 'body right (-y)'),
    ('r', 'nudge', (0.0, 0.0, 1.0), 'body up (+z)'),
    ('f', 'nudge', (0.0, 0.0, -1.0), 'body down (-z)'),
    ('+', 'speed', 1.25, 'nudge speed x 1.25'),
    ('-', 'speed', 0.8, 'nudge speed x 0.8'),
    ('l', 'law', None, 'switch the law: normal_tangent <-> linear'),
    (' ', 'stop', None, 'stop nudging (zero velocity)'),
    ('q', 'quit', None, 'quit (sends a zero command)'),
)
"""Each key: the action, its argument and what it does (the screen shows this table)."""
SPECS = [
    ParameterSpec('speed_mps', 0.005, 'Nudge speed, m/s', 0.0005, 0.1),
    ParameterSpec('max_speed_mps', 0.03, 'Largest nudge speed, m/s', 0.001, 0.1),
    ParameterSpec('nudge_s', 0.5, 'How long one key press moves the body, s', 0.05, 5.0),
    ParameterSpec('rate_hz', 20.0, 'Keyboard polling and /cmd_vel rate, Hz', 1.0, 200.0,
                  read_only=True),
    ParameterSpec('heartbeat_hz', 5.0, 'Rate of /operator/heartbeat (the robot counts the '
                  'operator gone after operator_timeout_s without one), Hz', 1.0, 100.0,
                  read_only=True),
    ParameterSpec('accommodation_node', 'body_accommodation', 'Node whose law is switched',
                  read_only=True),
]


def key_help():
    """Return the key table as text, one key a line."""
    shown = {' ': 'space'}
    return '\n'.join(f'  {shown.get(key, key):>5}  {text}' for key, _, _, text in KEY_BINDINGS)


class Keyboard:
    """Single key presses from a terminal (cbreak, no echo); the terminal is restored on exit."""

    def __init__(self, stream=None):
        self.stream = sys.stdin if stream is None else stream
        self.saved = None

    def __enter__(self):
        if self.stream.isatty():
            self.saved = termios.tcgetattr(self.stream)
            tty.setcbreak(self.stream)
        return self

    def __exit__(self, *_):
        self.restore()

    def restore(self):
        """Put the terminal back as it was."""
        if self.saved is not None:
            termios.tcsetattr(self.stream, termios.TCSADRAIN, self.saved)
            self.saved = None

    def keys(self):
        """Return the keys pressed since the last call (never blocks)."""
        pressed = ''
        fd = self.stream.fileno()
        while select.select([fd], [], [], 0.0)[0]:
            chunk = os.read(fd, 64).decode(errors='ignore')
            if not chunk:
                break
            pressed += chunk
        return pressed


class InsertionTeleopNode(Node):
    """The ``insertion_teleop`` node (see module docstring)."""

    NAME = 'insertion_teleop'
    PARAMETERS = SPECS
    """What ``--help`` and docs/nodes.md list."""

    def __init__(self, keyboard=None, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.values = declare(self, SPECS)
        handle_parameters(self, SPECS, apply=self.values.update)
        self.keyboard = (Keyboard() if keyboard is None else keyboard).__enter__()
        self.bindings = {key: (action, argument) for key, action, argument, _ in KEY_BINDINGS}
        self.publisher = self.create_publisher(Twist, names.CMD_VEL, topics.COMMAND_QOS)
        self.heartbeat_publisher = self.create_publisher(Header, names.OPERATOR_HEARTBEAT,
                                                         topics.HEARTBEAT_QOS)
        self.create_timer(1.0 / self.values['heartbeat_hz'], self._beat)
        self.start_client = self.create_client(Trigger, names.INSERTION_START_SERVICE)
        self.abort_client = self.create_client(Trigger, names.INSERTION_ABORT_SERVICE)
        self.parameter_client = self.create_client(
            SetParameters, f'/{self.values["accommodation_node"]}/set_parameters')
        self.law = LAWS[0]
        self.direction = (0.0, 0.0, 0.0)
        self.nudge_left = 0.0
        self.finished = False
        self.period = 1.0 / self.values['rate_hz']
        self.create_timer(self.period, self._poll)
        self.show(f'insertion_teleop: keys\n{key_help()}')

    def show(self, text):
        """Print a line for the operator (cbreak mode keeps the terminal's line endings)."""
        print(text, flush=True)

    def _beat(self):
        self.heartbeat_publisher.publish(Header(stamp=self.get_clock().now().to_msg(),
                                                frame_id=self.get_fully_qualified_name()))

    def _poll(self):
        for key in self.keyboard.keys():
            self.press(key)
        if self.nudge_left > 0.0:
            self.nudge_left -= self.period
            self._send(self.direction if self.nudge_left > 0.0 else (0.0, 0.0, 0.0))

    def press(self, key):
        """Act on one key press."""
        if key not in self.bindings:
            return
        action, argument = self.bindings[key]
        if action == 'nudge':
            self.direction, self.nudge_left = argument, self.values['nudge_s']
            self._send(argument)
        elif action == 'speed':
            speed = min(self.values['max_speed_mps'], self.values['speed_mps'] * argument)
            result = self.set_parameters([RosParameter('speed_mps', value=speed)])[0]
            self.show(f'nudge speed {1000.0 * self.values["speed_mps"]:.1f} mm/s'
                      + ('' if result.successful else f' ({result.reason})'))
        elif action == 'stop':
            self.nudge_left = 0.0
            self._send((0.0, 0.0, 0.0))
        elif action in ('start', 'abort'):
            self._call(self.start_client if action == 'start' else self.abort_client,
                       Trigger.Request(), action)
        elif action == 'law':
            self._switch_law()
        elif action == 'quit':
            self.finished = True

    def _send(self, direction):
        speed = min(self.values['speed_mps'], self.values['max_speed_mps'])
        message = Twist()
        message.linear.x, message.linear.y, message.linear.z = (speed * d for d in direction)
        self.publisher.publish(message)

    def _call(self, client, request, what):
        if not client.service_is_ready():
            self.show(f'{what}: {client.srv_name} is not available')
            return
        future = client.call_async(request)
        future.add_done_callback(lambda done: self.show(f'{what}: {self._answer(done)}'))

    @staticmethod
    def _answer(done):
        response = done.result()
        if hasattr(response, 'results'):
            result = response.results[0]
            return 'ok' if result.successful else f'refused: {result.reason}'
        return ('ok: ' if response.success else 'refused: ') + response.message

    def _switch_law(self):
        law = LAWS[(LAWS.index(self.law) + 1) % len(LAWS)]
        parameter = Parameter(name='law', value=ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value=law))
        self.law = law
        self._call(self.parameter_client, SetParameters.Request(parameters=[parameter]),
                   f'law {law}')

    def destroy_node(self):
        """Send a zero command, restore the terminal, then go."""
        self._send((0.0, 0.0, 0.0))
        self.publisher.wait_for_all_acked(Duration(seconds=0.5))
        self.keyboard.restore()
        super().destroy_node()


def main(args=None):
    """Run the ``insertion_teleop`` node."""
    run(InsertionTeleopNode, args)


if __name__ == '__main__':
    main()
