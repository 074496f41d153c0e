# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Bring up the node graph of a scenario: in processes (what a launch file does) or composed.

``hexapod-compliance bringup --scenario rig_sand`` starts ``sim_hardware``, ``leg_driver``,
``force_filter``, ``impedance_controller``, ``gait_generator``, ``body_accommodation`` and
``diagnostics_monitor`` with ``--params-file config/<scenario>.yaml`` and loopback-only DDS
discovery: by default in two container processes, ``hardware`` (the simulator and the driver,
over an in-process CAN bus) and ``control`` (the rest); ``--layout nodes`` gives each node a
process of its own, ``--layout composed`` runs them all in the bring-up's own process
(:data:`LAYOUTS`). Each process's output goes to a log file; on Ctrl-C (SIGINT) or SIGTERM the
processes are stopped one at a time, the last started first, and what does not stop in time is
killed (:func:`stop_processes`). Each process runs in a process group of its own, so a
terminal's Ctrl-C reaches the bring-up alone; each also gets SIGTERM if the bring-up itself dies
(Linux ``PR_SET_PDEATHSIG``, set by the process itself at start-up: see
:data:`PARENT_ENVIRONMENT`), so none is left orphaned. ``--set [NODE:]NAME=VALUE`` overrides a
parameter of the scenario's file (a bare NAME: every node). The bring-up prints the simulator's
pace whenever it changes: a machine that cannot keep real time is never silent
(:class:`PaceReport`).
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance.dds_environment import (
    discovery_settings, keep_user_discovery)
from hexapod_compliance.nodes.runner import (
    node_class, OwnParticipant, PARENT_ENVIRONMENT, spin_until_stopped, use_package_dds_profile)
from hexapod_compliance.overrides import parse_overrides, ros_arguments
from hexapod_compliance.resources import resource_path

NODES = ('sim_hardware', 'leg_driver', 'force_filter', 'impedance_controller',
         'gait_generator', 'body_accommodation', 'diagnostics_monitor')
HARDWARE = ('sim_hardware', 'leg_driver')
"""The nodes on the boards' bus: in one process they share an in-process CAN bus."""


def each_alone(nodes):
    """Return the processes of ``nodes`` one per node, ``{node: (node,)}``."""
    return {node: (node,) for node in nodes}


LAYOUTS = {
    'nodes': each_alone(NODES),
    'grouped': {'hardware': HARDWARE, 'control': tuple(n for n in NODES if n not in HARDWARE)},
}
"""The bring-up's processes, ``{process: its nodes}``: one per node (what a launch file of one
executable per node starts), or two containers (``hexapod_compliance.nodes.container``), the
default: on two cores the only layout that keeps real time (docs/decisions.md). ``composed``
(:func:`run_composed`) is all of them in the bring-up's own process."""
DEFAULT_LAYOUT = 'grouped'
IN_PROCESS_BUS = ('-p', 'sim_hardware:can_interface:=virtual',
                  '-p', 'leg_driver:can_interface:=virtual')
"""ROS arguments for the simulator and the driver in one process: a virtual bus, no socket."""
STOP_TIMEOUT_S = 10.0
STACK_DUMP_S = 1.0
"""How long a node that did not stop is given to print its stacks before it is killed."""
# A node started with PARENT_ENVIRONMENT set to its parent's PID asks for SIGTERM when the parent
# dies: in the child after exec, not with preexec_fn, which can deadlock a child forked from a
# process with threads (any process running DDS has them).


def scenario_file(scenario):
    """Return the parameter file of ``scenario``; FileNotFoundError lists the scenarios."""
    try:
        return resource_path(f'config/{scenario}.yaml')
    except FileNotFoundError:
        known = sorted(p.stem for p in resource_path('config').glob('*.yaml'))
        raise FileNotFoundError(f'no scenario {scenario!r}; scenarios: {known}') from None


def start_processes(scenario, log_directory, groups=None, extra_arguments=(),
                    parameter_file=None, extra_environment=None):
    """
    Start the nodes of ``scenario`` as processes; return ``{process: Popen}``.

    ``groups`` is ``{process: its nodes}``: a layout of :data:`LAYOUTS` (None: a process per
    node), or :func:`each_alone` of some nodes; a process of several nodes is a container, one
    of a single node runs that node's executable. ``parameter_file`` replaces the scenario's
    ``config/<scenario>.yaml``; ``extra_environment`` is added to every process's environment.
    A process's output goes to
    ``<process>.log`` in ``log_directory``.
    """
    parameters = parameter_file or scenario_file(scenario)
    log_directory = Path(log_directory)
    log_directory.mkdir(parents=True, exist_ok=True)
    processes = {}
    for name, members in (LAYOUTS['nodes'] if groups is None else groups).items():
        log = open(log_directory / f'{name}.log', 'w', encoding='utf-8')
        if len(members) == 1:
            program = ['-m', f'hexapod_compliance.nodes.{members[0]}']
        else:
            program = ['-m', 'hexapod_compliance.nodes.container', *members]
        bus = IN_PROCESS_BUS if set(HARDWARE) <= set(members) else ()
        command = [sys.executable, *program, '--ros-args', '--params-file', str(parameters),
                   *bus, *extra_arguments]
        environment = keep_user_discovery({**os.environ, **(extra_environment or {}),
                                           PARENT_ENVIRONMENT: str(os.getpid())})
        processes[name] = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                           env=environment, process_group=0)
        log.close()
    return processes


def stop_processes(processes, timeout=STOP_TIMEOUT_S):
    """
    Stop the processes one at a time, the last started first; return ``{name: exit code}``.

    Each is sent SIGINT and given ``timeout`` s; one that does not stop in time is first asked
    for its Python stacks (SIGUSR1: every node prints them to its log), then killed.

    One at a time because Fast DDS 2.14 can hang a participant's deletion while a discovery
    callback is in flight (eProsima/Fast-DDS#6513): stopped all at once, a node whose peers'
    endpoints were going away while it deleted its own participant hung in 3 of 28 stops of
    the graph here (gdb: rmw ``destroy_participant`` spinning in ``set_listener``, the receive
    thread blocked in ``onReaderDiscovery``), until its hang watchdog ended it; 0 of 20 since.
    """
    codes = {}
    for name, process in reversed(list(processes.items())):
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.send_signal(signal.SIGUSR1)
            time.sleep(STACK_DUMP_S)
            process.kill()
            process.wait()
        codes[name] = process.returncode
    return {name: codes[name] for name in processes}


def graph_defaults():
    """
    Return ``{node: {parameter: default}}`` of the graph's nodes (what ``--set`` types by).

    Every parameter of a node class's ``PARAMETERS``, and rclpy's own ``use_sim_time``.
    """
    return {name: {'use_sim_time': False,
                   **{spec.name: spec.default for spec in node_class(name).PARAMETERS}}
            for name in NODES}


def override_arguments(entries):
    """
    Return ``--set [NODE:]NAME=VALUE`` entries as ROS arguments, node by node.

    A bare NAME goes to every node that has that parameter (a ``-p NAME:=VALUE`` for all
    nodes would lose to the scenario file's entry under the node's name). ValueError names an
    unknown node, or a parameter that the node (or every node) lacks.
    """
    defaults = graph_defaults()
    changes = {}
    for node, values in parse_overrides(entries, defaults, None).items():
        if node is not None and node not in defaults:
            raise ValueError(f'--set {node}:...: no node {node!r}; nodes: {", ".join(NODES)}')
        for name, value in values.items():
            owners = [n for n in ([node] if node else NODES) if name in defaults[n]]
            if not owners:
                raise ValueError(f'--set {name}: not a parameter of {node or "any node"}')
            for owner in owners:
                changes.setdefault(owner, {})[name] = value
    return ros_arguments(changes)


class PaceReport:
    """
    Print the simulator's pace when its status changes level (WARN: the machine cannot keep up).

    A participant of its own in this process takes ``/diagnostics`` serialized and reads only
    the simulator's arrays, so the bring-up costs the graph next to nothing.
    """

    STATUS = 'sim_hardware: simulation'

    def __init__(self):
        from hexapod_compliance import names
        from hexapod_compliance.nodes import topics
        keep_user_discovery()
        self.participant = OwnParticipant('bringup')
        self.participant.node.create_subscription(
            DiagnosticArray, names.DIAGNOSTICS, self._on_diagnostics, topics.STATE_QOS,
            raw=True)
        self.spin, self.close = self.participant.spin, self.participant.close
        self.level = 0

    def _on_diagnostics(self, serialized):
        if self.STATUS.encode() not in serialized:
            return
        from rclpy.serialization import deserialize_message
        for status in deserialize_message(serialized, DiagnosticArray).status:
            if status.name == self.STATUS and status.level[0] != self.level:
                self.level = status.level[0]
                word = 'WARN' if self.level else 'OK'
                print(f'{self.STATUS} {word}: {status.message}', flush=True)


def run_processes(scenario, log_directory, duration=None, overrides=(), layout=DEFAULT_LAYOUT):
    """
    Run the graph as processes until Ctrl-C, SIGTERM, ``duration`` s, or a process dies.

    ``layout`` names the processes (:data:`LAYOUTS`); ``overrides``: ROS arguments added to
    every process's (:func:`override_arguments`).
    """
    pace = PaceReport()          # first: a failure to start rclpy leaves no node behind
    try:
        processes = start_processes(scenario, log_directory, extra_arguments=overrides,
                                    groups=LAYOUTS[layout])
    except BaseException:
        pace.close()
        raise
    print(f'scenario {scenario}: {len(NODES)} nodes in {len(processes)} processes '
          f'({layout}: {", ".join(processes)}), logs in {log_directory}', flush=True)
    print('DDS discovery of every node: ' +
          discovery_settings(use_package_dds_profile(keep_user_discovery(dict(os.environ)))),
          flush=True)
    stopping = []

    def request_stop(signum, _frame):
        stopping.append(signum)
    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    started = time.monotonic()
    try:
        while not stopping:
            dead = [name for name, p in processes.items() if p.poll() is not None]
            if dead:
                print(f'process(es) stopped: {", ".join(dead)}; stopping the graph', flush=True)
                break
            if duration is not None and time.monotonic() - started >= duration:
                break
            pace.spin(0.1)
    finally:
        pace.close()
        codes = stop_processes(processes)
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    print('stopped: ' + ', '.join(f'{n} ({c})' for n, c in codes.items()), flush=True)
    return 0 if all(code in (0, -signal.SIGINT) for code in codes.values()) else 1


def run_composed(scenario, duration=None, overrides=()):
    """
    Run every node of ``scenario`` in this process on one executor (``runner.process_executor``).

    ``overrides``: ROS arguments after the scenario's (:func:`override_arguments`); the
    simulator logs its own pace warnings here.
    """
    keep_user_discovery()
    import rclpy
    use_package_dds_profile()
    # One participant for every node, so no node rejoins the graph on a new one (the
    # simulation would start again with it): rejoin_after_s 0.
    arguments = ['bringup', '--ros-args', '--params-file', str(scenario_file(scenario)),
                 *IN_PROCESS_BUS, '-p', 'rejoin_after_s:=0.0', *overrides]
    rclpy.init(args=arguments)
    node_classes = [node_class(name) for name in NODES]
    end = None if duration is None else time.monotonic() + duration
    spin_until_stopped(
        node_classes, lambda _: end is None or time.monotonic() < end,
        args=arguments,
        started=lambda nodes: print(f'scenario {scenario}: {len(nodes)} nodes composed in one '
                                    'process; DDS discovery: ' + discovery_settings(os.environ),
                                    flush=True))
    return 0
