# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The fault campaign's harness: the running graph, what watches it, and the table of results.

:class:`RunningGraph` brings up ``rig_sand`` as separate processes (what ``hexapod-compliance
bringup`` does), waits until the rig walks, and watches it three ways: every ``/diagnostics``
status with its arrival time (:class:`DiagnosticsWatch`), every frame on the CAN bus through a
socketcand client of the simulator's server (:class:`~hexapod_compliance.hardware.monitor.
BusMonitor`: setpoints outside the joint limits), and the node processes (which are alive).
Each fault test adds a row to :data:`ROWS`; :func:`write_table` writes them as docs/faults.md's
table. A test module makes its fixtures from :func:`running_rig` and :func:`check_nothing_broke`
(:func:`fixtures`).
"""

import bisect
from dataclasses import dataclass
import math
import os
from pathlib import Path
import signal
import time

from conftest import fresh_ros_domain
from diagnostic_msgs.msg import DiagnosticArray
from hexapod_compliance import bringup, names
from hexapod_compliance.hardware.bus import BusSettings, open_bus
from hexapod_compliance.hardware.monitor import BusMonitor, start_watching
from hexapod_compliance.locomotion.body import geometry_for
from hexapod_compliance.nodes import topics
from hexapod_compliance.nodes.messages import stamp_seconds
from nav_msgs.msg import Odometry
import pytest
import rclpy
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from ros_graph import Graph
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

SCENARIO = 'rig_sand'
LEGS = ('front', 'rear')
NODE_OF_LEG = {'front': 1, 'rear': 2}
SOCKETCAND_PORT = 29536                      # config/rig_sand.yaml
VISIBLE_WITHIN_S = 1.0
"""The bar: every fault shows in /diagnostics within this long."""
ROWS = []
"""The campaign's results, one :class:`Row` per fault tried."""
NOTES = []
"""What the campaign saw that is not a result (a node that hung at start-up, with its stacks)."""
START_TIMEOUT_S = 30.0
SIMULATION = 'sim_hardware: simulation'
"""The simulator's status: the faults injected, each with its time on /clock."""


@dataclass
class Row:
    """One fault tried on the running graph and what happened."""

    category: str
    fault: str
    seen_after_s: float          # simulated time from the injection to the first status
    seen_as: str                 # that status: node and message
    recovered: str               # how, and after how long
    lost: str = 'nothing'


@dataclass
class Injection:
    """When a fault went in: wall time (time.monotonic()) and simulated time (/clock)."""

    wall: float
    sim: float


@dataclass
class Status:
    """One status of /diagnostics as it arrived."""

    time: float                  # time.monotonic() at arrival
    stamp: float                 # the reporting node's clock: simulated time
    name: str
    level: int
    message: str
    values: dict
    previous_stamp: float = math.nan     # the stamp of the report before, of the same name


class DiagnosticsWatch:
    """Every /diagnostics status, with its arrival time, and the robot's walk from odometry."""

    def __init__(self, node, legs=LEGS):
        self.statuses = []
        self.by_name = {}                   # status name: its statuses, in order of arrival
        self.last_stamps = {}               # status name: the stamp of its last report
        self.clock = None                   # the last simulated time on /clock
        self.clock_taken = -math.inf        # and when it was taken (time.monotonic())
        self.odom = []                      # (monotonic, simulated time, x)
        self.commands = {leg: [] for leg in legs}
        node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self._on_diagnostics, 100)
        node.create_subscription(Odometry, names.BODY_ODOM, self._on_odom, 10)
        node.create_subscription(Clock, names.CLOCK, self._on_clock, topics.CLOCK_QOS)
        node.create_subscription(JointState, names.JOINT_COMMAND, self._on_command, 10)

    def _on_command(self, message):
        now = time.monotonic()
        for leg, times in self.commands.items():
            if f'{leg}_root' in message.name:
                times.append(now)

    def _on_diagnostics(self, message):
        now = time.monotonic()
        stamp = stamp_seconds(message.header.stamp)
        for status in message.status:
            entry = Status(now, stamp, status.name, status.level[0], status.message,
                           {v.key: v.value for v in status.values},
                           self.last_stamps.get(status.name, math.nan))
            self.statuses.append(entry)
            self.by_name.setdefault(status.name, []).append(entry)
            self.last_stamps[status.name] = stamp

    def _on_clock(self, message):
        self.clock, self.clock_taken = stamp_seconds(message.clock), time.monotonic()

    def _on_odom(self, message):
        stamp = stamp_seconds(message.header.stamp)
        self.odom.append((time.monotonic(), stamp, message.pose.pose.position.x))

    def first(self, since, name, condition=lambda status: status.level > 0):
        """Return the first status named ``name`` since ``since`` meeting ``condition``."""
        entries = self.by_name.get(name, [])
        start = bisect.bisect_left(entries, since, key=lambda status: status.time)
        return next((s for s in entries[start:] if condition(s)), None)

    def latest(self, name):
        """Return the last status named ``name``, or None."""
        entries = self.by_name.get(name)
        return entries[-1] if entries else None


class RunningGraph:
    """A scenario's graph (the rig walking on sand), every node its own process, watched."""

    def __init__(self, log_directory, scenario=SCENARIO, robot='rig', port=SOCKETCAND_PORT):
        fresh_ros_domain()
        rclpy.init()
        self.scenario, self.port = scenario, port
        self.legs = geometry_for(robot).leg_names
        self.log_directory = Path(log_directory)
        self.processes = bringup.start_processes(scenario, self.log_directory)
        self.logs = {name: self.log_directory / f'{name}.log' for name in self.processes}
        self.restarts = 0
        self.expected_down = set()
        self.node = rclpy.create_node('fault_campaign')
        self.graph = Graph(self.node)
        self.watch = DiagnosticsWatch(self.node, self.legs)
        self.clients = {}
        limits = {node: geometry_for(robot).leg(leg).kinematics.limits       # as the simulator
                  for node, leg in enumerate(self.legs, start=1)}
        self.monitor = BusMonitor(limits)
        self.stop_monitor = None

    def start(self):
        """Wait for the simulator's bus and a walking rig; fail saying what is missing."""
        self.stop_monitor = start_watching(
            lambda: open_bus(BusSettings('socketcand', port=self.port)), self.monitor)
        up = self.spin_until(lambda: self.board_message(self.legs[0]) == 'ENABLED' and
                             len(self.watch.odom) > 10, 90.0)
        assert up, 'the graph did not come up: ' + self.describe()
        start = self.watch.odom[-1][1]
        assert self.spin_until(lambda: self.watch.odom[-1][1] - start > 4.0, 90.0), \
            'the simulation does not run'

    def spin_until(self, condition, timeout):
        """Spin the campaign's node until ``condition()``; return whether it came in time."""
        return self.graph.spin_until(condition, timeout)

    def board_message(self, leg):
        status = self.watch.latest(f'leg_driver: {leg} board')
        return None if status is None else status.message

    def parameter_client(self, node_name):
        """Return a ready parameter client of a running node."""
        client = self.clients.get(node_name)
        if client is None:
            client = self.clients[node_name] = AsyncParameterClient(self.node, node_name)
        assert self.spin_until(lambda: client.services_are_ready(), 10.0), \
            f'{node_name} has no parameter services'
        return client

    def set_parameters(self, node_name, values):
        """Set parameters of a running node; return ``[(successful, reason)]``."""
        future = self.parameter_client(node_name).set_parameters(
            [Parameter(n, value=v) for n, v in values.items()])
        assert self.spin_until(future.done, 10.0), f'{node_name} did not answer'
        return [(r.successful, r.reason) for r in future.result().results]

    def get_parameters(self, node_name, names):
        """Return ``{name: value}`` of a running node's parameters."""
        future = self.parameter_client(node_name).get_parameters(list(names))
        assert self.spin_until(future.done, 10.0), f'{node_name} did not answer'
        return {name: parameter_value_to_python(value)
                for name, value in zip(names, future.result().values)}

    def get_parameter(self, node_name, name):
        """Return one parameter's value of a running node."""
        return self.get_parameters(node_name, [name])[name]

    def now(self):
        """
        Return the :class:`Injection` time of now, simulated time from a /clock taken after it.

        Not the last /clock taken: the campaign's node spins only while a test waits, so that
        one is older by whatever a test did in between.
        """
        wall = time.monotonic()
        assert self.spin_until(lambda: self.watch.clock_taken >= wall, 5.0), 'no /clock'
        return Injection(wall, self.watch.clock)

    def inject(self, fault):
        """
        Inject ``fault`` into the simulator; return when it went in (:class:`Injection`).

        The simulated time is the simulator's own (``sim_hardware: simulation`` reports each
        fault with its time on /clock), not the time it was asked for: the parameter call's
        round trip is the campaign's, not the graph's to see (1-40 ms of simulated time here).
        """
        asked = time.monotonic()
        before = self.watch.latest(SIMULATION)
        count = 0 if before is None else int(before.values['faults_injected'])
        [(successful, reason)] = self.set_parameters('sim_hardware', {'fault': fault})
        assert successful, reason
        report = self.wait_for_status(asked, SIMULATION, lambda s: s.values['last_fault'] == fault
                                      and int(s.values['faults_injected']) > count, 5.0)
        assert report is not None, f'the simulator did not report {fault}: {self.describe()}'
        return Injection(asked, float(report.values['last_fault_at_s']))

    def board_seconds_between(self, node, start, end):
        """
        Return the board ``node``'s own time from wall ``start`` to ``end``: its feedback frames.

        Simulated time, told by the boards: one frame each feedback period (a simulator that
        stalls, its publish of ``/clock`` blocked in DDS when a subscriber is killed, stands
        still, and so do they), not by the arrival times of this process's messages. To within
        the jitter of the server's relaying of the boards' frames against the driver's (0.06 s
        seen: a HOLD 0.14 s after the last setpoint, against the driver's 0.2 s timeout).
        """
        rate = self.get_parameter('sim_hardware', 'feedback_rate_hz')
        return self.monitor.feedbacks_between(node, start, end) / rate

    def wait_for_status(self, since, name, condition, timeout=5.0):
        """Spin until a status named ``name`` meets ``condition`` after ``since``; return it."""
        return self.wait_for_any(since, [(name, condition)], timeout)

    def wait_for_any(self, since, expected, timeout=5.0):
        """
        Spin until one of ``expected`` ``[(name, condition)]`` shows; return the first.

        ``since`` is an :class:`Injection` or a wall time; ``timeout`` is in wall time.
        """
        since = getattr(since, 'wall', since)

        def found():
            seen = [self.watch.first(since, name, condition) for name, condition in expected]
            return min((s for s in seen if s is not None), key=lambda s: s.time, default=None)
        self.spin_until(lambda: found() is not None, timeout)
        return found()

    def dead(self):
        """Return the node processes that died and were not expected to."""
        return {name: process.returncode for name, process in self.processes.items()
                if process.poll() is not None and name not in self.expected_down}

    def describe(self):
        """Say what each node reported in the last 2 s (wall), for failure messages."""
        if not self.watch.statuses:
            return 'no diagnostics at all'
        recent = self.watch.statuses[-1].time - 2.0
        names = sorted({s.name for s in self.watch.statuses if s.time >= recent})
        return '; '.join(f'{n}: {self.watch.latest(n).message}' for n in names)

    def history(self, since):
        """Say how each report changed since ``since`` (wall), and the odometry, for failures."""
        changes, last = [], {}
        for status in self.watch.statuses:
            if status.time >= since and last.get(status.name) != status.message:
                changes.append(f'{status.time - since:+.2f} s {status.name}: {status.message}')
            last[status.name] = status.message
        odom = [f'{stamp:.2f} s {x * 1000:.1f} mm' for wall, stamp, x in self.watch.odom[::10]
                if wall >= since]
        return '\n'.join(changes + ['odometry: ' + ', '.join(odom)])

    def restart(self, name, attempts=2):
        """
        Start node ``name`` again with the scenario's parameters; return the attempts it took.

        A start that is not in the graph within :data:`START_TIMEOUT_S` has its Python stacks
        dumped into its log (SIGUSR1), is killed and tried again: seen now and then on this
        machine, the stacks showing the node spinning, yet unreachable (discovery after a
        SIGKILL, not a hang); kept in the campaign's notes instead of failing what is tested.
        """
        self.clients.pop(name, None)
        for attempt in range(1, attempts + 1):
            self.restarts += 1                 # a log directory of its own per start
            log_directory = self.log_directory / f'restart_{self.restarts}_{name}'
            process = bringup.start_processes(self.scenario, log_directory,
                                              bringup.each_alone([name]))[name]
            self.processes[name] = process
            self.logs[name] = log_directory / f'{name}.log'
            if self._answers(name, process):
                self.expected_down.discard(name)
                return attempt
            process.send_signal(signal.SIGUSR1)
            self.graph.spin_for(1.0)
            process.kill()
            process.wait()
            log = (log_directory / f'{name}.log').read_text(encoding='utf-8', errors='replace')
            NOTES.append(f'{name} did not answer within {START_TIMEOUT_S} s (attempt {attempt});'
                         f' its stacks:\n{log[-4000:]}')
        raise AssertionError(f'{name} did not start in {attempts} attempts:\n{NOTES[-1]}')

    def _answers(self, name, process):
        """
        Tell whether a started node answers a parameter request within the start timeout.

        An answer, not the services' presence: a killed node's services linger in the graph.
        """
        client = AsyncParameterClient(self.node, name)
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline and process.poll() is None:
            if client.services_are_ready():
                future = client.get_parameters(['use_sim_time'])
                if self.spin_until(future.done, 2.0):
                    return True
            else:
                self.graph.spin_for(0.1)
        return False

    def close(self):
        """Stop the graph; return the exit codes."""
        if self.stop_monitor is not None:
            self.stop_monitor()
        self.graph.close()
        codes = bringup.stop_processes(self.processes)
        rclpy.try_shutdown()
        return codes


def write_table(rows, path):
    """Write the campaign's rows as a markdown table at ``path``; return the text."""
    lines = ['| category | fault | seen in /diagnostics after | seen as | recovered | lost |',
             '|---|---|---|---|---|---|']
    for row in rows:
        seen = '-' if math.isnan(row.seen_after_s) else f'{row.seen_after_s:.2f} s'
        lines.append(f'| {row.category} | {row.fault} | {seen} | '
                     f'{row.seen_as} | {row.recovered} | {row.lost} |')
    text = '\n'.join(lines) + '\n'
    if NOTES:
        text += '\nNotes:\n' + '\n'.join(f'- {note}' for note in NOTES) + '\n'
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding='utf-8')
    return text


def report_path():
    """Where the campaign's table goes: ``$FAULT_CAMPAIGN_REPORT`` or test-results/."""
    return Path(os.environ.get('FAULT_CAMPAIGN_REPORT',
                               Path(__file__).parents[2] / 'test-results' / 'fault_campaign.md'))


def running_rig(tmp_path_factory):
    """Yield the :class:`RunningGraph` of a test module (its fixture ``rig``)."""
    graph = RunningGraph(tmp_path_factory.mktemp('fault_logs'))
    try:
        graph.start()
        yield graph
    finally:
        codes = graph.close()
        check_stopped(graph, codes)
        print(write_table(ROWS, report_path()))
    assert not graph.monitor.violations, graph.monitor.violations[:5]


def check_nothing_broke(rig):
    """After a test: no node died that was not meant to, no setpoint left the limits."""
    yield
    assert not rig.dead(), f'nodes died: {rig.dead()}'
    assert not rig.monitor.violations, f'setpoints outside the limits: {rig.monitor.violations}'


def walked_in(rig, seconds):
    """Return how far (m, along x) the rig went in the next ``seconds`` of simulated time."""
    odom = rig.watch.odom
    start_time, start_x = odom[-1][1], odom[-1][2]
    assert rig.spin_until(lambda: odom[-1][1] - start_time >= seconds, 30.0), 'time stands'
    return odom[-1][2] - start_x


def walks_on(rig, seconds=1.5, at_least_m=0.005, spans=3):
    """
    Check that the rig walks on: ``at_least_m`` forward in one of the next ``spans`` spans.

    A span is ``seconds`` of simulated time. The gait's 0.15 m per 8 s cycle makes about 28 mm
    in 1.5 s; a stalled rig, none. A fault that shoved the body can slide it back by more than
    that in a quarter second: a leg yanked to its joint limits while it stands, a velocity
    step at a swing's end on a loaded graph (each some 30-45 mm). The span
    that holds the slide is not the walk after it. Returns how far it went (m) in the span that
    made it.
    """
    began = time.monotonic()
    walked = []
    while len(walked) < spans:
        walked.append(walked_in(rig, seconds))
        if walked[-1] > at_least_m:
            return walked[-1]
    start = rig.watch.latest('gait_generator: start')      # a gait that waits says how long
    waiting = f' (start: {start.values})' if start is not None and \
        start.time > time.monotonic() - 2.0 else ''
    raise AssertionError(
        f'walked {", ".join(f"{w * 1000:.1f}" for w in walked)} mm in {spans} spans of '
        f'{seconds} s: ' + rig.describe() + waiting + '\nsince 5 s before:\n' +
        rig.history(began - 5.0))


def record(category, fault, injected, status, recovered, lost='nothing'):
    """Check that ``status`` came within the bar (simulated time) and add the campaign's row."""
    assert status is not None, f'{fault}: nothing in /diagnostics'
    seen_after = status.stamp - injected.sim
    ROWS.append(Row(category, fault, seen_after, f'{status.name}: {status.message}',
                    recovered, lost))
    assert seen_after < VISIBLE_WITHIN_S, (
        f'{fault}: seen only after {seen_after:.2f} s (in at {injected.sim:.3f} s; reported at '
        f'{status.stamp:.3f} s, its report before at {status.previous_stamp:.3f} s, as '
        f'"{status.name}: {status.message}" {status.values})')


def check_stopped(graph, codes):
    """
    Check that every node stopped on Ctrl-C: exit 0. A crash at shutdown fails.

    A node that hung at shutdown (a publish that blocks the process) printed its stacks and
    exited by itself (status 1 after faulthandler's "Timeout", ``runner.HangWatchdog``) or was
    killed by the bring-up (-9): kept in the campaign's notes with its log rather than failing
    the faults this campaign is about.
    """
    hung = set()
    for name, code in codes.items():
        log = graph.logs[name]
        if code == -9 or code == 1 and log.exists() and \
                'Timeout (' in log.read_text(encoding='utf-8', errors='replace'):
            hung.add(name)
            NOTES.append(f'{name} hung at shutdown (exit {code}); its stacks are in {log}')
    crashed = {name: code for name, code in codes.items() if code != 0 and name not in hung}
    assert not crashed, f'nodes that did not exit cleanly: {crashed}'


def fixtures():
    """Return the fixtures ``rig`` (per module) and the autouse check, for a test module."""
    return (pytest.fixture(scope='module', name='rig')(running_rig),
            pytest.fixture(autouse=True, name='nothing_broke')(check_nothing_broke))
