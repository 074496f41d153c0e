# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
A recorded bag as a :class:`~hexapod_compliance.analysis.timeseries.Trace`, and its measures.

Times are the bag's receive timestamps (the recorder's clock: simulated time when it ran with
``use_sim_time``), in seconds from the first message. A leg's samples are its
rows of ``/feet/force/filtered``; its other series (raw force, desired force, stance, contact,
estimator state) are taken as their latest value at each sample (zero-order hold, NaN before
the first one). The body comes from ``/body/odom``, the joints from
``/joint_states``; an insertion from ``/insertion/state`` (F_n, contact, F_p, phase), with the
tool force of ``/tool/wrench`` held at each of its samples. Any bag with these topics can be
judged, from simulation or the robot.
"""

import math
from pathlib import Path

from hexapod_compliance.analysis.metrics import evaluate
from hexapod_compliance.analysis.timeseries import LEG_CHANNELS, Trace
from hexapod_compliance.bags.storage import BagError, TYPESTORE
from hexapod_compliance.frames import roll_pitch_yaw
from hexapod_compliance.locomotion.body import HEXAPOD_LEGS, joint_names, RIG_LEGS
from hexapod_compliance.names import (
    BODY_ODOM, FOOT_REFERENCES, FORCE_FILTERED, FORCE_RAW, IMPEDANCE_STATE, INSERTION_STATE,
    JOINT_STATES, TOOL_WRENCH)
from hexapod_compliance.robot_messages import feet_references, feet_wrenches, impedance_rows
import numpy as np

FLAGS = {'stance': lambda m: {'stance': float(m.data)},
         'contact': lambda m: {'contact': float(m.data)}}
"""The per-leg topics ``/<leg>/<name>``: their fields in the trace."""
WHOLE_ROBOT = {
    FORCE_FILTERED: lambda m: {leg: {'force': w[2], 'transfer_force': w[0]}
                               for leg, w in feet_wrenches(m).items()},
    FORCE_RAW: lambda m: {leg: {'raw_force': w[2]} for leg, w in feet_wrenches(m).items()},
    FOOT_REFERENCES: lambda m: {leg: {'desired_force': force[2]}
                                for leg, (_, force) in feet_references(m).items()},
    IMPEDANCE_STATE: lambda m: {leg: dict(zip(('k_e_hat', 'x_e_hat', 'xi'), row[:3]))
                                for leg, row in impedance_rows(m).items()},
}
"""The whole-robot topics: ``{leg: {field: value}}`` of a message."""


def _leg_and_flag(topic):
    parts = topic.strip('/').split('/', 1)
    if len(parts) == 2 and parts[0] in RIG_LEGS + HEXAPOD_LEGS and parts[1] in FLAGS:
        return parts[0], parts[1]
    return None, None


def _per_leg(topic, message):
    """
    Return ``[(leg, channel, fields)]`` of a per-leg or whole-robot message.

    A malformed whole-robot message (names and values that do not pair up) gives none.
    """
    if topic in WHOLE_ROBOT:
        try:
            legs = WHOLE_ROBOT[topic](message)
        except ValueError:
            return []
        return [(leg, topic, fields) for leg, fields in legs.items()]
    leg, flag = _leg_and_flag(topic)
    return [] if leg is None else [(leg, flag, FLAGS[flag](message))]


def read_series(path):
    """
    Read a bag's judged topics: ``(start ns, legs, body, joints, tool)``.

    ``legs[leg][channel] = (times s, {field: values})``; ``body`` and ``joints`` are lists of
    ``(time s, values)``; ``tool`` maps ``/tool/wrench`` and ``/insertion/state`` to such lists.
    Raises :class:`BagError` when the bag cannot be read.
    """
    from rosbags.highlevel import AnyReader
    path = Path(path)
    if not (path / 'metadata.yaml').exists():
        raise BagError(f'{path} is not a closed rosbag2 bag (no metadata.yaml)')
    legs, body, joints = {}, [], []
    tool = {TOOL_WRENCH: [], INSERTION_STATE: []}
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        start = reader.start_time
        wanted = [c for c in reader.connections if _leg_and_flag(c.topic)[0] or
                  c.topic in WHOLE_ROBOT or c.topic in (BODY_ODOM, JOINT_STATES) or
                  c.topic in tool]
        for connection, timestamp, data in reader.messages(connections=wanted):
            message = reader.deserialize(data, connection.msgtype)
            seconds = (timestamp - start) * 1e-9
            if connection.topic in WHOLE_ROBOT or _leg_and_flag(connection.topic)[0]:
                for leg, channel, values in _per_leg(connection.topic, message):
                    times, fields = legs.setdefault(leg, {}).setdefault(channel, ([], {}))
                    times.append(seconds)
                    for name, value in values.items():
                        fields.setdefault(name, []).append(float(value))
            elif connection.topic == BODY_ODOM:
                pose = message.pose.pose
                q = pose.orientation
                body.append((seconds, (pose.position.x, pose.position.y, pose.position.z,
                                       *roll_pitch_yaw((q.x, q.y, q.z, q.w)))))
            elif connection.topic == TOOL_WRENCH:
                force = message.wrench.force
                tool[TOOL_WRENCH].append((seconds, (force.x, force.y, force.z)))
            elif connection.topic == INSERTION_STATE:
                tool[INSERTION_STATE].append((seconds, tuple(message.data[:4])))
            else:
                joints.append((seconds, message))
    return start, legs, body, joints, tool


def _hold(sample_times, times, values):
    """Latest value at or before each sample time; NaN before the first."""
    if not times:
        return np.full(len(sample_times), math.nan)
    index = np.searchsorted(np.asarray(times), sample_times, side='right') - 1
    held = np.asarray(values, dtype=float)[np.clip(index, 0, None)]
    held[index < 0] = math.nan
    return held


def read_trace(path):
    """Return the bag at ``path`` as a Trace (see module docstring)."""
    _, legs, body, joints, tool = read_series(path)
    if not legs:
        raise BagError(f'{path} has no {FORCE_FILTERED} to judge')
    robot = 'rig' if set(legs) <= set(RIG_LEGS) else 'hexapod'
    leg_names = RIG_LEGS if robot == 'rig' else HEXAPOD_LEGS
    names = tuple(name for leg in leg_names for name in joint_names(leg))
    trace = Trace(robot, names, metadata={'bag': str(path), 'runner': 'bag'})
    for leg, channels in legs.items():
        if FORCE_FILTERED not in channels:
            continue
        sample_times = np.asarray(channels[FORCE_FILTERED][0])
        columns = {}
        for channel, (times, fields) in channels.items():
            for name, values in fields.items():
                columns[name] = _hold(sample_times, times, values)
        series = trace.leg(leg)
        for index, moment in enumerate(sample_times):
            series.append(moment, tuple(columns[name][index] if name in columns else math.nan
                                        for name in LEG_CHANNELS))
    for moment, values in body:
        trace.body.append(moment, values)
    _insertion_series(trace, tool)
    for moment, message in joints:
        lookup = {name: i for i, name in enumerate(message.name)}
        row = []
        for name in names:
            i = lookup.get(name)
            for array in (message.position, message.velocity, message.effort):
                row.append(float(array[i]) if i is not None and i < len(array) else math.nan)
        trace.joints.append(moment, row)
    return trace


def _insertion_series(trace, tool):
    """Fill the trace's ``tool`` series at the ``/insertion/state`` samples."""
    states = tool[INSERTION_STATE]
    if not states:
        return
    sample_times = np.array([moment for moment, _ in states])
    wrench_times = [moment for moment, _ in tool[TOOL_WRENCH]]
    held = [_hold(sample_times, wrench_times, [values[i] for _, values in tool[TOOL_WRENCH]])
            for i in range(3)]
    for index, (moment, (normal_force, contact, programmed, phase)) in enumerate(states):
        trace.tool.append(moment, (held[0][index], held[1][index], held[2][index],
                                   normal_force, contact, phase))
    trace.metadata['normal_force_n'] = float(states[-1][1][2])


def bag_records(path, settle_s=2.0):
    """Measure every leg of the bag at ``path``: a list of records (DESIGN section 6)."""
    trace = read_trace(path)
    records = []
    for leg in trace.legs:
        records.append({'bag': Path(path).name, 'leg': leg, 'runner': 'bag',
                        **evaluate(trace, leg, settle_s)})
    return records
