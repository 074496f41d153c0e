# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Every topic and service name of the package (the contract: docs/design.md).

No ROS here: the bags, the experiments and the nodes spell a name once, here; the QoS is beside
the nodes (:mod:`hexapod_compliance.nodes.topics`).
"""

JOINT_STATES = '/joint_states'
TOOL_WRENCH = '/tool/wrench'
BODY_ODOM = '/body/odom'
CLOCK = '/clock'
DIAGNOSTICS = '/diagnostics'
CMD_VEL = '/cmd_vel'
OPERATOR_HEARTBEAT = '/operator/heartbeat'
"""std_msgs/Header from the operator's station (``insertion_teleop``) while it runs: its
``frame_id`` names the station. Heard once and then silent, the operator is gone."""
BODY_ACCOMMODATION = '/body/accommodation'
INSERTION_PHASE = '/insertion/phase'
EMERGENCY_STOPPED = '/emergency_stopped'
"""std_msgs/Bool, latched: true from ``/emergency_stop`` (or a board heard in its stop) until
``/leg_driver/enable`` true resets the boards."""
INSERTION_STATE = '/insertion/state'
INSERTION_STATE_LABELS = ('normal_force', 'contact', 'programmed_normal_force', 'phase')
"""Layout of ``/insertion/state`` (std_msgs/Float64MultiArray): F_n (N), contact (0/1), F_p (N),
the phase's :attr:`~hexapod_compliance.control.insertion.Phase.index`."""

ENABLE_SERVICE = '/leg_driver/enable'
EMERGENCY_STOP_SERVICE = '/emergency_stop'
INSERTION_START_SERVICE = '/insertion/start'
INSERTION_ABORT_SERVICE = '/insertion/abort'


def leg_topic(leg, name):
    """Return the per-leg topic ``/<leg>/<name>``, e.g. ``/front/contact``."""
    return f'/{leg}/{name}'


CONTACT = 'contact'
STANCE = 'stance'
"""The per-leg flags (std_msgs/Bool, ``/<leg>/contact`` and ``/<leg>/stance``): sent on change
and every :data:`~hexapod_compliance.nodes.messages.STATE_REPEAT_S`."""

# The whole-robot topics: one message per cycle for every leg the publisher serves (their
# layouts: hexapod_compliance.robot_messages).
JOINT_COMMAND = '/joint_command'
"""sensor_msgs/JointState: joint position commands (rad) of the legs a controller serves, one
message per control cycle, stamped with the force sample they answer."""
FORCE_RAW = '/feet/force/raw'
FORCE_FILTERED = '/feet/force/filtered'
"""sensor_msgs/MultiDOFJointState: one wrench per foot (``joint_names`` ``<leg>_foot``, each in
its foot's frame, +z the ground pushing up), one message per sensor cycle holding every leg
with a new sample."""
FOOT_REFERENCES = '/feet/reference'
"""sensor_msgs/MultiDOFJointState, frame base_link: per foot ``<leg>_foot`` its reference
position (``transforms[i].translation``, m) and the desired force on it (``wrench[i].force``,
N; the controllers track its z), one message per gait cycle for every leg."""
IMPEDANCE_STATE = '/impedance/state'
"""std_msgs/Float64MultiArray, one message per control cycle: a row per leg that cycled
(``layout.dim[0].label``: their names, space-separated), a column per
:data:`~hexapod_compliance.control.force_tracking.STATE_LABELS` (``layout.dim[1]``)."""
BAG_GAPS = '/bag_recorder/gaps'
"""diagnostic_msgs/DiagnosticArray that ``bag_recorder`` writes into its own bag, one per gap of a
topic (a status each: ``hardware_id`` the topic, ``values`` its length and the bag times of
its ends), stamped at the arrival that ended it: the bag says where nothing came."""
BAG_PLAYER_PAUSE_SERVICE = '/bag_player/pause'
"""std_srvs/SetBool of ``bag_player``: true pauses the replay, false resumes it."""
