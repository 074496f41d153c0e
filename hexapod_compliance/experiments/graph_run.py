# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
An experiment through the real node graph: separate processes, DDS topics, a recorded bag.

The scenario's parameter file is copied with the experiment's changes (the controller's
``mode``, the scenario's gait parameters, and a ``bag_recorder`` writing to the bag
directory), the graph is brought up as processes (as ``bringup`` does) with the recorder,
run for the scenario's duration of *simulated* time (read off ``/clock``), and stopped with
SIGINT so the bag closes cleanly. The measures come from the bag
(:func:`hexapod_compliance.bags.reader.bag_records`), exactly as for a recording of the robot.
Disturbance scenarios are lockstep-only: their spikes are scheduled from the moment the robot
leaves its stand, which only the lockstep runner knows exactly.
"""

from pathlib import Path
import time

from hexapod_compliance import bringup
from hexapod_compliance.dds_environment import keep_dds_local
from hexapod_compliance.experiments.scenarios import scenario as find_scenario
from hexapod_compliance.names import (
    BODY_ACCOMMODATION, BODY_ODOM, CLOCK, CMD_VEL, CONTACT, DIAGNOSTICS, FOOT_REFERENCES,
    FORCE_FILTERED, FORCE_RAW, IMPEDANCE_STATE, INSERTION_PHASE, INSERTION_START_SERVICE,
    INSERTION_STATE, JOINT_COMMAND, JOINT_STATES, leg_topic, STANCE, TOOL_WRENCH)
from hexapod_compliance.resources import resource_path
import yaml

PROCESSES = {**bringup.LAYOUTS['nodes'], 'bag_recorder': ('bag_recorder',)}
"""A process per node, and the recorder in one of its own. Not the bring-up's default (two
processes): through it the graph's insertion aborted in 2 of 4 runs of the suite, on contact
lost while the control process fell behind (docs/decisions.md)."""
STARTUP_TIMEOUT_S = 60.0
STEADY_S, STEADY_GAP_S = 1.0, 0.1
"""An insertion starts once the tool force has come for STEADY_S of simulated time without a
gap over STEADY_GAP_S (half the accommodation's force timeout): while the graph's processes
start on two cores the tool force can pause for longer than the force timeout, and an insertion
started then aborts on a stale force."""
RECORDED = (JOINT_STATES, BODY_ODOM, CLOCK, DIAGNOSTICS, TOOL_WRENCH, BODY_ACCOMMODATION,
            INSERTION_STATE, INSERTION_PHASE, CMD_VEL, FORCE_RAW, FORCE_FILTERED, FOOT_REFERENCES,
            IMPEDANCE_STATE, JOINT_COMMAND)
LEG_TOPICS = (CONTACT, STANCE)
"""The per-leg topics recorded, ``/<leg>/<name>``; the whole-robot ones are in RECORDED."""


def experiment_parameters(name, controller, bag_directory, path, nodes=None):
    """
    Write the graph's parameter file for one experiment to ``path``; return the path.

    The scenario's file with its gait and overrides, as the lockstep run reads it, then
    ``nodes`` ``{node: {parameter: value}}``.
    """
    scenario = find_scenario(name)
    if scenario.sensor_spikes or scenario.force_overrides:
        raise ValueError(f'{name} has disturbances: run it in lockstep (without --graph)')
    with open(resource_path(f'config/{scenario.config}.yaml'), encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    node, name = ('body_accommodation', 'law') if scenario.insertion_start_s is not None \
        else ('impedance_controller', 'mode')
    document.setdefault(node, {}).setdefault('ros__parameters', {})[name] = controller
    document.setdefault('gait_generator', {}).setdefault('ros__parameters', {}).update(
        scenario.gait)
    for node, values in {**scenario.overrides, **(nodes or {})}.items():
        document.setdefault(node, {}).setdefault('ros__parameters', {}).update(values)
    from hexapod_compliance.locomotion.body import geometry_for
    legs = geometry_for(scenario.robot).leg_names
    document['bag_recorder'] = {'ros__parameters': {
        'output': str(bag_directory), 'storage': 'mcap',
        'topics': list(RECORDED) + [leg_topic(leg, name) for leg in legs for name in LEG_TOPICS]}}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(document, stream, sort_keys=False)
    return path


class ClockWatcher:
    """A small rclpy node in this process that follows ``/clock``."""

    def __init__(self):
        keep_dds_local()
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from std_srvs.srv import Trigger

        from hexapod_compliance.nodes import topics
        from hexapod_compliance.nodes.messages import stamp_seconds
        self.rclpy = rclpy
        rclpy.init(args=[])
        self.node = rclpy.create_node('experiment_clock')
        self.seconds = None
        self.node.create_subscription(
            Clock, CLOCK, lambda m: setattr(self, 'seconds', stamp_seconds(m.clock)),
            topics.CLOCK_QOS)
        self.recorded = set()
        self.tool_stamp, self.tool_steady_since = None, None
        self.node.create_subscription(
            WrenchStamped, TOOL_WRENCH,
            lambda m: self._on_tool(stamp_seconds(m.header.stamp)), topics.SENSOR_QOS)
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics,
                                      topics.STATE_QOS)
        self.trigger = Trigger
        self.start_insertion = self.node.create_client(Trigger, INSERTION_START_SERVICE)
        self.insertion_answer = None
        self.insertion_refusals = []
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def _on_diagnostics(self, array):
        """Keep the topics the recorder has written a message of (its status's counts)."""
        for status in array.status:
            if status.name == 'bag_recorder':
                self.recorded |= {kv.key for kv in status.values
                                  if kv.key.startswith('/') and kv.value not in ('', '0')}

    def _on_tool(self, stamp):
        if self.tool_stamp is None or not 0.0 <= stamp - self.tool_stamp <= STEADY_GAP_S:
            self.tool_steady_since = stamp
        self.tool_stamp = stamp

    def tool_force_steady(self):
        """Tell whether the tool force has come without a gap for the last ``STEADY_S``."""
        return self.tool_stamp is not None and \
            self.tool_stamp - self.tool_steady_since >= STEADY_S

    def ask_to_insert(self):
        """
        Call ``/insertion/start`` once it is there, and again while it refuses.

        As an operator would: a start refused for a moment (no fresh ``/tool/wrench`` under
        load) is asked for again, the refusals kept in ``insertion_refusals``.
        """
        answer = self.insertion_answer
        if answer is not None and answer.done() and not answer.result().success:
            self.insertion_refusals.append(answer.result().message)
            answer = self.insertion_answer = None
        if answer is None and self.start_insertion.service_is_ready():
            self.insertion_answer = self.start_insertion.call_async(self.trigger.Request())

    def spin(self, seconds):
        """Spin for up to ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        """Destroy the node and shut rclpy down."""
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def run_graph_experiment(name, controller, duration_s=None, bag_directory=None, log=print,
                         settle_s=None, nodes=None):
    """
    Run scenario ``name`` through the node graph and measure it from its bag.

    Returns the record of the scenario's measured leg (``runner: graph``, ``bag``). An
    insertion is asked for through ``/insertion/start`` at the scenario's start time, once the
    recorder has written the insertion's state and the tool force, and the tool force comes
    steadily (``STEADY_S``).
    """
    from hexapod_compliance.bags.reader import bag_records
    scenario = find_scenario(name)
    duration = scenario.duration_s if duration_s is None else float(duration_s)
    stamp = time.strftime('%Y%m%d-%H%M%S')
    bag = Path(bag_directory or f'bags/{name}-{controller}-{stamp}')
    logs = Path('log') / f'experiment-{name}-{controller}-{stamp}'
    parameters = experiment_parameters(name, controller, bag.resolve(),
                                       logs / 'parameters.yaml', nodes)
    processes = bringup.start_processes(name, logs, parameter_file=parameters, groups=PROCESSES)
    log(f'{name} / {controller}: {len(processes)} processes ({", ".join(processes)}), logs in '
        f'{logs}, bag {bag}')
    watcher = ClockWatcher()
    try:
        started = time.monotonic()
        start_clock = None
        while True:
            watcher.spin(0.2)
            dead = [n for n, p in processes.items() if p.poll() is not None]
            if dead:
                raise RuntimeError(f'process(es) {dead} stopped; see {logs}')
            if watcher.seconds is None:
                if time.monotonic() - started > STARTUP_TIMEOUT_S:
                    raise RuntimeError(f'no /clock after {STARTUP_TIMEOUT_S} s; see {logs}')
                continue
            start_clock = watcher.seconds if start_clock is None else start_clock
            # Not before the bag holds the insertion's state and force: the bag starts idle.
            if scenario.insertion_start_s is not None and \
                    watcher.seconds - start_clock >= scenario.insertion_start_s and \
                    {INSERTION_STATE, TOOL_WRENCH} <= watcher.recorded and \
                    watcher.tool_force_steady():
                watcher.ask_to_insert()
            if watcher.seconds - start_clock >= duration:
                break
        if watcher.insertion_refusals:
            log(f'/insertion/start refused {len(watcher.insertion_refusals)} times before it '
                f'was taken: {watcher.insertion_refusals[0]}')
    finally:
        watcher.close()
        codes = bringup.stop_processes(processes)
    log('stopped: ' + ', '.join(f'{n} ({c})' for n, c in codes.items()))
    settle = scenario.settle_s if settle_s is None else settle_s
    records = {r['leg']: r for r in bag_records(bag, settle)}
    record = {'scenario': name, 'controller': controller, 'runner': 'graph',
              'figure': scenario.figure, 'bag': str(bag), 'measured_leg': scenario.measured_leg,
              'duration_s': duration,
              **{k: v for k, v in records[scenario.measured_leg].items()
                 if k not in ('bag', 'leg', 'runner')}}
    return record
