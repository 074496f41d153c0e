# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
``body_accommodation``: body velocity from the force error (hexapod paper eq. 5).

The measured force is ``/tool/wrench`` (``source: tool``) or the sum of every leg's
``/<leg>/force/filtered`` (``source: feet``); the law is
:class:`~hexapod_compliance.control.accommodation.Accommodation`. Publishes
``/body/accommodation`` at ``rate_hz``, zero when the force is older than ``force_timeout_s``.
"""

from geometry_msgs.msg import TwistStamped, WrenchStamped
from hexapod_compliance.control.accommodation import Accommodation
from hexapod_compliance.locomotion.body import geometry_for
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import node_seconds, wrench_array
from hexapod_compliance.nodes.parameters import (
    declare, declare_legs, LEGS_HELP, ParameterSpec, validating_callback)
from hexapod_compliance.nodes.runner import run
import numpy as np
from rclpy.node import Node

STRUCTURAL = [
    ParameterSpec('robot', 'rig', 'Robot', choices=('rig', 'hexapod'), read_only=True),
    ParameterSpec('source', 'feet', 'Force measured: the tool sensor or the sum of the feet',
                  choices=('tool', 'feet'), read_only=True),
    ParameterSpec('rate_hz', 50.0, 'Publishing rate, Hz', 1.0, 1000.0, read_only=True),
]
TUNABLE = [
    ParameterSpec('gains', [0.0, 0.0, 0.0], 'Diagonal of G_f along x, y, z, (m/s)/N'),
    ParameterSpec('programmed_force', [0.0, 0.0, 0.0], 'Programmed force F_p along x, y, z, N'),
    ParameterSpec('max_speed_mps', 0.05, 'Limit of the accommodation speed, m/s', 0.0, 1.0),
    ParameterSpec('force_timeout_s', 0.2, 'Force older than this: zero velocity', 0.01, 10.0),
]


class BodyAccommodationNode(Node):
    """The ``body_accommodation`` node (see module docstring)."""

    NAME = 'body_accommodation'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        settings = declare(self, STRUCTURAL)
        legs = declare_legs(self, geometry_for(settings['robot']))
        self.values = declare(self, TUNABLE)
        self.law = Accommodation(self.values['gains'], self.values['programmed_force'],
                                 self.values['max_speed_mps'])
        self.add_on_set_parameters_callback(validating_callback(TUNABLE, self._apply))
        self.forces = {}
        if settings['source'] == 'tool':
            self.create_subscription(WrenchStamped, topics.TOOL_WRENCH,
                                     lambda m: self._store('tool', m), topics.SENSOR_QOS)
        else:
            for leg in legs:
                self.create_subscription(WrenchStamped,
                                         topics.leg_topic(leg, topics.FORCE_FILTERED),
                                         lambda m, leg=leg: self._store(leg, m),
                                         topics.SENSOR_QOS)
        self.sources = ['tool'] if settings['source'] == 'tool' else legs
        self.publisher = self.create_publisher(TwistStamped, topics.BODY_ACCOMMODATION,
                                               topics.COMMAND_QOS)
        self.create_timer(1.0 / settings['rate_hz'], self._publish)

    def _apply(self, changes):
        merged = {**self.values, **changes}
        self.law.configure(merged['gains'], merged['programmed_force'], merged['max_speed_mps'])
        self.values = merged

    def _store(self, source, message):
        self.forces[source] = (node_seconds(self),
                               wrench_array(message)[:3])

    def _publish(self):
        now = self.get_clock().now()
        seconds = node_seconds(self)
        fresh = [force for stamp, force in self.forces.values()
                 if seconds - stamp <= self.values['force_timeout_s']]
        velocity = np.zeros(3)
        if len(fresh) == len(self.sources):
            try:
                velocity = self.law.velocity(np.sum(fresh, axis=0))
            except ValueError:
                velocity = np.zeros(3)
        message = TwistStamped()
        message.header.stamp = now.to_msg()
        message.header.frame_id = 'base_link'
        message.twist.linear.x, message.twist.linear.y, message.twist.linear.z = \
            (float(v) for v in velocity)
        self.publisher.publish(message)


def main(args=None):
    """Run the ``body_accommodation`` node."""
    run(BodyAccommodationNode, STRUCTURAL + [LEGS_HELP] + TUNABLE, args)


if __name__ == '__main__':
    main()
