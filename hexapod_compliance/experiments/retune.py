# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Offline re-tuning: replay a recorded walk into the control nodes with other parameters.

``hexapod-compliance retune BAG --set k_d=400 --set force_filter:cutoff_hz=10`` replays the
bag's inputs of the control loop (raw foot forces, joint states, the gait's references, desired
forces and stance flags) with ``bag_player`` on the bag's own ``/clock`` into fresh
``force_filter`` and ``impedance_controller`` processes (``use_sim_time``) started with the
changed parameters, records what they answer (filtered forces, joint commands, estimator
state) with ``bag_recorder``, and compares it with what the original run answered to the same
samples. Joint commands carry the stamp of the force sample they answer, so they are compared
sample by sample; the estimator state is compared by its statistics. The loop is open (the
replayed robot does not feel the new commands): this shows how the controller reacts to the
same data, which is what re-tuning from a recording can show.
"""

import math
from pathlib import Path
import time

from hexapod_compliance import bringup
from hexapod_compliance.bags.storage import TYPESTORE
from hexapod_compliance.dds_environment import keep_dds_local
from hexapod_compliance.locomotion.body import HEXAPOD_LEGS, joint_names, RIG_LEGS
from hexapod_compliance.names import (
    BAG_PLAYER_PAUSE_SERVICE, DIAGNOSTICS, FOOT_REFERENCES, FORCE_FILTERED, FORCE_RAW,
    IMPEDANCE_STATE, JOINT_COMMAND, JOINT_STATES, leg_topic)
from hexapod_compliance.overrides import parse_overrides
from hexapod_compliance.robot_messages import feet_wrenches, impedance_rows
import numpy as np
import yaml

INPUTS = (FORCE_RAW, FOOT_REFERENCES)
LEG_INPUTS = ('stance',)
"""The per-leg inputs replayed, ``/<leg>/<name>``."""
OUTPUTS = (FORCE_FILTERED, JOINT_COMMAND, IMPEDANCE_STATE)
NODES = ('force_filter', 'impedance_controller', 'bag_recorder', 'bag_player')
DONE_TIMEOUT_S = 600.0


def _defaults():
    from hexapod_compliance.nodes import force_filter, impedance_controller
    return {module.__name__.rsplit('.', 1)[1]: {spec.name: spec.default for spec in
                                                module.STRUCTURAL + module.TUNABLE}
            for module in (force_filter, impedance_controller)}


def parse_changes(entries):
    """Parse ``['k_d=400', 'force_filter:cutoff_hz=10']`` into ``{node: {name: value}}``."""
    return parse_overrides(entries, _defaults(), 'impedance_controller')


def _messages(path, topic):
    """Yield the deserialized messages of one topic of a bag."""
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(path)], default_typestore=TYPESTORE) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        for connection, _, data in reader.messages(connections=connections):
            yield reader.deserialize(data, connection.msgtype)


def _bag_legs(path, samples=50):
    """Return the bag's topics and the legs of its raw forces (in its first ``samples``)."""
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(path)]) as reader:
        topics = {c.topic for c in reader.connections}
    seen = set()
    for count, message in enumerate(_messages(path, FORCE_RAW)):
        seen.update(feet_wrenches(message))
        if count >= samples:
            break
    return topics, [leg for leg in RIG_LEGS + HEXAPOD_LEGS if leg in seen]


def _stamped(path, topic, values):
    """``{header stamp ns: values(message)}`` of a stamped topic of a bag."""
    return {message.header.stamp.sec * 10**9 + message.header.stamp.nanosec: values(message)
            for message in _messages(path, topic)}


def _leg_commands(message):
    lookup = dict(zip(message.name, message.position))
    return {leg: [lookup[name] for name in joint_names(leg)]
            for leg in RIG_LEGS + HEXAPOD_LEGS if all(n in lookup for n in joint_names(leg))}


def _leg_values(stamped, leg):
    return {stamp: values[leg] for stamp, values in stamped.items() if leg in values}


def _states(path, leg):
    rows = [impedance_rows(message).get(leg) for message in _messages(path, IMPEDANCE_STATE)]
    return np.array([row[:3] for row in rows if row is not None] or np.zeros((0, 3)))


def compare_runs(original, retuned, legs):
    """Per leg: how the re-tuned answers differ from the original ones (a list of records)."""
    records = []
    commands = [_stamped(path, JOINT_COMMAND, _leg_commands) for path in (original, retuned)]
    forces = [_stamped(path, FORCE_FILTERED, feet_wrenches) for path in (original, retuned)]
    for leg in legs:
        old, new = (_leg_values(stamped, leg) for stamped in commands)
        common = sorted(set(old) & set(new))
        difference = np.array([np.subtract(new[s], old[s]) for s in common])
        old_force, new_force = (_leg_values(stamped, leg) for stamped in forces)
        shared = sorted(set(old_force) & set(new_force))
        force = np.array([new_force[s][2] - old_force[s][2] for s in shared])
        record = {'leg': leg, 'commands_compared': len(common),
                  'command_rms_difference_rad': float(np.sqrt(np.mean(difference ** 2)))
                  if len(common) else math.nan,
                  'filtered_force_rms_difference_n': float(np.sqrt(np.mean(force ** 2)))
                  if len(shared) else math.nan}
        for label, path in (('original', original), ('retuned', retuned)):
            states = _states(path, leg)
            for index, name in enumerate(('k_e_hat', 'x_e_hat', 'xi')):
                record[f'{name}_mean_{label}'] = float(np.mean(states[:, index])) \
                    if len(states) else math.nan
        records.append(record)
    return records


def _wait_until_played(processes, logs, watched):
    keep_dds_local()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import SetBool
    from diagnostic_msgs.msg import DiagnosticArray
    from hexapod_compliance.nodes import topics
    rclpy.init(args=[])
    node = rclpy.create_node('retune_watch')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    state = {}
    node.create_subscription(
        DiagnosticArray, DIAGNOSTICS,
        lambda m: state.update({s.name: s.message for s in m.status}), topics.STATE_QOS)

    def spin_until(condition, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            dead = [n for n, p in processes.items() if p.poll() is not None]
            if dead:
                raise RuntimeError(f'node(s) {dead} stopped; see {logs}')
            if condition():
                return True
        return False
    try:
        client = node.create_client(SetBool, BAG_PLAYER_PAUSE_SERVICE)

        def ready():
            return client.service_is_ready() and \
                node.count_subscribers(JOINT_STATES) >= 1 and \
                all(node.count_subscribers(topic) >= 1 for topic in watched)
        if not spin_until(ready, 60.0):
            counts = {t: node.count_subscribers(t) for t in [JOINT_STATES, *watched]}
            raise RuntimeError(f'the replay graph did not come up ({counts}, pause service '
                               f'{client.service_is_ready()}); see {logs}')
        spin_until(lambda: False, 1.0)                # let the recorder find the topics
        future = client.call_async(SetBool.Request(data=False))
        spin_until(future.done, 10.0)
        if not spin_until(lambda: state.get('bag_player') == 'done', DONE_TIMEOUT_S):
            raise RuntimeError(f'the replay did not finish; see {logs}')
        spin_until(lambda: False, 1.0)                # the last answers reach the recorder
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def retune(bag, changes, out, log=print):
    """Replay ``bag`` with ``changes`` (``{node: {name: value}}``); return comparison records."""
    bag, out = Path(bag), Path(out)
    topics, legs = _bag_legs(bag)
    if not legs:
        raise ValueError(f'{bag} has no {FORCE_RAW}: nothing to replay')
    robot = 'rig' if set(legs) <= set(RIG_LEGS) else 'hexapod'
    inputs = [JOINT_STATES, *INPUTS] + [leg_topic(leg, name) for leg in legs
                                        for name in LEG_INPUTS]
    missing = sorted(set(inputs) - topics)
    if missing:
        raise ValueError(f'{bag} lacks the inputs {missing}')
    retuned = out / 'retuned'
    parameters = {
        '/**': {'ros__parameters': {'use_sim_time': True, 'robot': robot, 'legs': legs}},
        'force_filter': {'ros__parameters': dict(changes.get('force_filter', {}))},
        'impedance_controller': {'ros__parameters': dict(changes.get('impedance_controller',
                                                                     {}))},
        'bag_recorder': {'ros__parameters': {
            'output': str(retuned.resolve()),
            'topics': list(OUTPUTS)}},
        'bag_player': {'ros__parameters': {'bag': str(bag.resolve()), 'topics': inputs,
                                           'publish_clock': True, 'start_paused': True,
                                           'use_sim_time': False}},
    }
    unknown = sorted(set(changes) - {'force_filter', 'impedance_controller'})
    if unknown:
        raise ValueError(f'only force_filter and impedance_controller are re-tuned, not '
                         f'{unknown}')
    out.mkdir(parents=True, exist_ok=True)
    path = out / 'parameters.yaml'
    path.write_text(yaml.safe_dump(parameters, sort_keys=False), encoding='utf-8')
    logs = out / 'logs'
    processes = bringup.start_processes('retune', logs, bringup.each_alone(NODES),
                                        parameter_file=path)
    log(f'replaying {bag} into force_filter and impedance_controller; logs in {logs}')
    try:
        # Played once the filter and the recorder listen (the recorder subscribes to the
        # controller's commands when it has found them).
        _wait_until_played(processes, logs, [FORCE_RAW, JOINT_COMMAND])
    finally:
        bringup.stop_processes(processes)
    return compare_runs(bag, retuned, legs)


def format_comparison(records):
    """Format the comparison as a Markdown table."""
    lines = ['| leg | commands | command rms diff [mrad] | filtered rms diff [N] | '
             'xi mean (orig -> new) | k_e_hat mean [kN/m] (orig -> new) |',
             '|---|---|---|---|---|---|']
    for r in records:
        lines.append(
            f"| {r['leg']} | {r['commands_compared']} | "
            f"{1000 * r['command_rms_difference_rad']:.2f} | "
            f"{r['filtered_force_rms_difference_n']:.3f} | "
            f"{r['xi_mean_original']:.1f} -> {r['xi_mean_retuned']:.1f} | "
            f"{r['k_e_hat_mean_original'] / 1e3:.2f} -> {r['k_e_hat_mean_retuned'] / 1e3:.2f} |")
    return '\n'.join(lines)
