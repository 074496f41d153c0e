# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The operator station on a second host: the robot in one network namespace, the station in another.

The robot side runs the insertion's bring-up and an observer that records what arrives there
(/body/odom, every /cmd_vel, /insertion/phase, the operator's and the commands' statuses in
/diagnostics). The station runs ``insertion_teleop``, driven through its keyboard (a pipe: an
operator holding a key), and a ``bag_recorder``. Then the link's faults, one after the other:
a 5 s partition, a link that flaps (down and up every second for 10 s), a throttled link
(``tbf`` 64 kbit/s, 400 ms of queue, both ways), and, with an insertion sliding on the funnel,
the teleop killed (SIGKILL) and started again. Each fault's figures go to
``test-results/two_hosts.md`` (docs/faults.md's table). No multicast frame may cross the link:
discovery goes to the static peer alone.

The namespaces need root and iproute2: without them this test fails and says so (it is what
shows that the robot stops when its operator's link does); ``-m 'not two_hosts'`` leaves it out.
"""

import bisect
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from hexapod_compliance import names
from hexapod_compliance.locomotion.gait_cycle import MAX_ACCEL_MPS2, VELOCITY_TIMEOUT_S
from hexapod_compliance.nodes.messages import DIAGNOSTICS_PERIOD_S
import pytest
from two_hosts import available, TwoHosts

pytestmark = [pytest.mark.slow, pytest.mark.graph, pytest.mark.two_hosts]

OBSERVER = """
import json, signal, sys, time
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('robot_observer')
record = {'body': [], 'commands': [], 'phases': [], 'statuses': []}
clock = [None]
def stamp(message):
    return message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec
def on_odom(m):
    clock[0] = stamp(m)
    p = m.pose.pose.position
    record['body'].append((time.monotonic(), clock[0], p.x, p.y, p.z))
node.create_subscription(Odometry, '/body/odom', on_odom, 50)
# An arrival on the robot's clock: the stamp of the latest odometry (10 ms steps).
node.create_subscription(Twist, '/cmd_vel', lambda m: record['commands'].append(
    (time.monotonic(), clock[0], m.linear.x, m.linear.y, m.linear.z)), 50)
def on_phase(m):
    if not record['phases'] or record['phases'][-1][2] != m.data:
        record['phases'].append((time.monotonic(), clock[0], m.data))
node.create_subscription(String, '/insertion/phase', on_phase, 10)
WATCHED = ('gait_generator: operator', 'gait_generator: commands',
           'body_accommodation: insertion')
operator, insertion = [''], ['']
def on_diagnostics(m):
    for s in m.status:
        if s.name == 'gait_generator: operator':
            operator[0] = s.message
        if s.name == 'body_accommodation: insertion':
            insertion[0] = s.message
        if s.name in WATCHED:
            values = {kv.key: kv.value for kv in s.values}
            record['statuses'].append((time.monotonic(), stamp(m), s.name, s.level[0],
                                       s.message, values.get('commanded_mps', '')))
node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 50)
stop = []
signal.signal(signal.SIGINT, lambda *_: stop.append(1))
written = 0.0
while not stop:
    rclpy.spin_once(node, timeout_sec=0.05)
    if time.monotonic() - written > 0.3 and clock[0] is not None:
        phase = record['phases'][-1][2] if record['phases'] else ''
        json.dump({'sim': clock[0], 'phase': phase, 'commands': len(record['commands']),
                   'operator': operator[0], 'y': record['body'][-1][3],
                   'insertion': insertion[0]},
                  open(sys.argv[2] + '.tmp', 'w'))
        import os
        os.replace(sys.argv[2] + '.tmp', sys.argv[2])
        written = time.monotonic()
json.dump(record, open(sys.argv[1], 'w'))
"""

SPEED_MPS = 0.02
"""The teleop's nudge speed (its ``speed_mps``)."""
KEY_PERIOD_S = 0.2
"""The operator presses the nudge key this often (a held key repeats): shorter than nudge_s."""
STANDS_AFTER_S = 4.0
"""Simulated time after the last command by which the body stands: under 3 mm of drift."""
STAND_RADIUS_M = 0.002
"""A standing body stays this close to where it stands (a landing leg jiggles it by ~1 mm)."""
DRIFT_M = 0.003
"""How far a standing body may drift from ``STANDS_AFTER_S`` to the next command."""
HELD_CREEP_MM_PER_S = 2.0
"""A held insertion's body may creep on its compliant legs, but at under a third of the tube's
sliding on the funnel (4-6 mm/s): measured 0-0.9 mm/s from 4 s after the operator went."""
COMMAND_STOPS_WITHIN_S = VELOCITY_TIMEOUT_S + SPEED_MPS / MAX_ACCEL_MPS2 + \
    2 * DIAGNOSTICS_PERIOD_S
"""The gait's commanded velocity is reported zero this long (simulated) after the last command:
the timeout, the smoother's ramp down, and two periods of ``gait_generator: commands`` (the
report's own period, and its delay against the observer's time of the command)."""


class Operator:
    """The station's teleop, its keyboard a pipe: it holds a nudge key, or presses one key."""

    def __init__(self, hosts, directory, name, state):
        self.state = state
        self.process = hosts.start('station', [
            sys.executable, '-m', 'hexapod_compliance.nodes.insertion_teleop', '--ros-args',
            '-p', f'speed_mps:={SPEED_MPS}'], open(directory / f'{name}.log', 'w'),
            stdin=subprocess.PIPE)

    def press(self, key):
        self.process.stdin.write(key.encode())
        self.process.stdin.flush()

    def hold(self, key, seconds):
        """Hold ``key`` for ``seconds`` of the robot's simulated time."""
        for _ in robot_seconds(self.state, seconds):
            self.press(key)


def robot_seconds(state, seconds, period_s=KEY_PERIOD_S):
    """
    Yield every ``period_s`` (wall) until the robot's clock has run ``seconds``.

    A fault lasts in the robot's time, the time its bars are in: on a loaded machine the
    simulation runs slower than the wall, and a fault timed on the wall would be too short.
    """
    start = robot_state(state)['sim']
    deadline = time.monotonic() + 10.0 * seconds + 30.0
    while robot_state(state).get('sim', start) - start < seconds:
        assert time.monotonic() < deadline, f"the robot's clock ran under {seconds:g} s"
        yield
        time.sleep(period_s)


def wait_robot(state, seconds):
    """Wait ``seconds`` of the robot's simulated time."""
    for _ in robot_seconds(state, seconds):
        pass


def back_across(operator, state, start_y, within_m=0.015):
    """
    Drive the body back across the funnel's axis to where it started; return how far it was.

    The faults' driving leaves it some centimetres off, more or less from run to run; the
    insertion then starts where the scenario puts it (a tube 5 cm further off meets the plate).
    """
    wait_robot(state, 1.0)                           # the last nudge ends, the body settles
    offset = robot_state(state)['y'] - start_y
    first = offset
    deadline = time.monotonic() + 60.0
    while abs(offset) > within_m and time.monotonic() < deadline:
        key = 'd' if offset > 0 else 'a'
        if abs(offset) > 3 * within_m:
            operator.hold(key, (abs(offset) - within_m) / (0.75 * SPEED_MPS))
        else:
            operator.press(key)                      # one nudge: 0.5 s, under 10 mm
        wait_robot(state, 1.0)
        offset = robot_state(state)['y'] - start_y
    assert abs(offset) <= within_m, f'the body stayed {offset * 1000:.0f} mm off its start'
    return first


def start_insertion(operator, state, attempts=2):
    """
    Start the insertion from the teleop and wait until the tube slides on the funnel.

    Return the reasons of the attempts that aborted before it did: the robot's own graph on
    two cores shared with the station has missed its tool force for longer than it holds an
    insertion (docs/faults.md), which is not the link's doing.
    """
    aborted = []
    for _ in range(attempts):
        operator.press('i')
        wait_for(lambda: robot_state(state).get('phase') in ('following', 'aborted'), 60.0,
                 'the insertion on the funnel')
        if robot_state(state)['phase'] == 'following':
            return aborted
        aborted.append(robot_state(state).get('insertion', 'aborted'))
        time.sleep(1.0)
    raise AssertionError(f'the insertion aborted {attempts} times before the funnel: {aborted}')


def wait_for(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.2)
    raise AssertionError(f'waited {timeout:g} s for {what}')


def robot_state(path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def position(body, moment):
    """Return where the body was (x, y, z, m) at its last sample before ``moment`` (simulated)."""
    index = bisect.bisect_right([sample[1] for sample in body], moment) - 1
    return body[max(index, 0)][2:5]


def distance(body, start, end):
    """Return how far (m) the body is at ``end`` from where it was at ``start`` (simulated)."""
    return math.dist(position(body, end), position(body, start))


def body_stop_time(body, start, end, radius_m=STAND_RADIUS_M):
    """
    Return how long after ``start`` (simulated s) the body stays within ``radius_m`` of ``end``.

    Its position at ``end`` is where it stands; a settling leg jiggles it by a millimetre,
    which is not moving on.
    """
    final = position(body, end)
    away = [s[1] for s in body if start <= s[1] <= end and math.dist(s[2:5], final) > radius_m]
    return (max(away) if away else start) - start


def peak_speed(body, start, end, window_s=1.0):
    """Return the body's largest speed in the plane over ``window_s`` windows (m/s)."""
    samples = [s for s in body if start <= s[1] <= end]
    peak, j = 0.0, 0
    for i, sample in enumerate(samples):
        while j < len(samples) and samples[j][1] < sample[1] + window_s:
            j += 1
        if j < len(samples):
            later = samples[j]
            peak = max(peak, math.hypot(later[2] - sample[2], later[3] - sample[3]) /
                       (later[1] - sample[1]))
    return peak


def commanded_speeds(statuses, start, end):
    """Return ``[(sim, |v|)]`` of the gait's commanded velocity reported in ``[start, end]``."""
    found = []
    for _, sim, name, _, _, commanded in statuses:
        if name == 'gait_generator: commands' and start <= sim <= end and commanded:
            found.append((sim, math.hypot(*(float(v) for v in commanded.split()[:3]))))
    return found


class Timeline:
    """The robot's record on its own clock: wall (monotonic) to simulated time."""

    def __init__(self, record):
        self.record = record
        self.body = record['body']
        self.walls = [sample[0] for sample in self.body]

    def sim(self, wall):
        """Return the robot's simulated time at ``wall`` (its last odometry before it)."""
        index = max(0, bisect.bisect_right(self.walls, wall) - 1)
        return self.body[index][1]

    def moving_commands(self):
        return [c for c in self.record['commands']
                if c[1] is not None and math.hypot(c[2], c[3]) > 0.0]

    def operator_back(self, since):
        """Return ``[sim]`` of the first report of the operator present after it was gone."""
        gone = [s[0] for s in self.record['statuses']
                if s[2] == 'gait_generator: operator' and s[3] == 1 and s[0] >= since]
        back = [s[1] for s in self.record['statuses'] if s[2] == 'gait_generator: operator'
                and s[3] == 0 and gone and s[0] > gone[0]]
        return back[:1]

    def statuses(self, name, begin, end):
        """Return the statuses ``name`` that arrived in ``[begin, end]`` (wall)."""
        return [s for s in self.record['statuses'] if s[2] == name and begin <= s[0] <= end]


class Fault:
    """A fault: its wall times, outages (the operator unheard), and whether the body drives."""

    def __init__(self, name, driving=True):
        self.name, self.driving = name, driving
        self.begin = self.end = None
        self.outages = []
        """``(down, up)`` wall times while nothing of the operator could cross."""

    def outage_figures(self, timeline):
        """Return ``[(outage s, command zero s after the last command or None)]`` (simulated)."""
        figures = []
        for down, up in self.outages:
            last = max((c[1] for c in timeline.moving_commands() if c[0] <= up),
                       default=math.nan)
            up_sim = timeline.sim(up)
            zero = [t for t, speed in commanded_speeds(timeline.record['statuses'], last, up_sim)
                    if speed == 0.0]
            figures.append((up_sim - last, zero[0] - last if zero else None))
        return figures

    def measure(self, timeline, resume_s):
        """Return the fault's figures from the robot's record (simulated seconds)."""
        body = timeline.body
        begin, end = timeline.sim(self.begin), timeline.sim(self.end)
        ended = end                         # the fault's end; a held fault's ``end`` moves below
        if not self.driving:                # held until the robot hears its operator again
            end = min([end] + timeline.operator_back(self.begin))
        moving = timeline.moving_commands()
        # The body's last command: the operator's last one before the link came back (else
        # before the fault's end), or the station's end (killed).
        until = self.outages[-1][1] if self.outages else self.end
        last = max((c[1] for c in moving if c[0] <= until), default=math.nan) \
            if self.driving else begin
        # The body stands until the first command after the last one, if one came.
        still = min([end] + [c[1] for c in moving if c[1] > last]) if self.driving else end
        outages = self.outage_figures(timeline)
        long_enough = [zero for length, zero in outages if length > COMMAND_STOPS_WITHIN_S]
        # The insertion's phases from the robot's first report of a hold (until it misses the
        # operator's heartbeat for a second, the insertion goes on), else from the fault's start.
        held = [s[0] for s in timeline.statuses('body_accommodation: insertion', self.begin,
                                                self.end + 1.0) if 'held' in s[4]]
        held_in_fault = [t for t in held if t <= self.end]
        since = held_in_fault[0] if held_in_fault else self.begin
        phases = [p[2] for p in timeline.record['phases'] if p[0] <= since][-1:] + \
            [p[2] for p in timeline.record['phases'] if since < p[0] <= self.end]
        return {
            'fault': self.name, 'simulated_s': round(end - begin, 1),
            'moving_commands_in_outages': sum(
                1 for c in moving for down, up in self.outages if down + 0.5 <= c[0] <= up),
            'command_zero_after_s': max((math.inf if zero is None else round(zero, 2)
                                         for zero in long_enough), default='-')
            if self.driving else '-',
            'body_stands_after_s': round(body_stop_time(body, last, still), 2),
            'stop_distance_mm': round(1000 * distance(body, last, still), 1),
            'drift_from_stands_mm': round(1000 * distance(body, last + STANDS_AFTER_S, still), 1)
            if still - last > STANDS_AFTER_S + 0.5 else '-',
            'drift_mm_per_s': round(1000 * distance(body, last + STANDS_AFTER_S, still) /
                                    (still - last - STANDS_AFTER_S), 2)
            if still - last > STANDS_AFTER_S + 0.5 else '-',
            'peak_mps': round(peak_speed(body, begin - 2.0, end + resume_s), 4),
            'peak_commanded_mps': round(max((speed for _, speed in commanded_speeds(
                timeline.record['statuses'], begin - 2.0, end + resume_s)), default=math.nan), 4)
            if self.driving else '-',
            'operator_gone_seen': bool([s for s in timeline.statuses(
                'gait_generator: operator', self.begin, self.end + 1.0) if s[3] == 1]),
            'insertion_held_seen': bool(held),
            'phases': ' '.join(dict.fromkeys(phases)) or '-',
            'commands_after': bool([c for c in moving if c[0] > self.end]),
            'moved_after_mm': round(1000 * distance(body, ended, ended + resume_s), 1)}


@pytest.fixture
def hosts():
    reason = available()
    if reason:
        pytest.fail(f'two hosts cannot be made here: {reason}. This test needs root and '
                    "iproute2; -m 'not two_hosts' leaves it out")
    with TwoHosts() as pair:
        yield pair


def station_gaps(bag):
    """Return ``[(topic, length s)]`` of the gaps in the station's bag, read by mcap's reader."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    gaps = []
    for file in sorted(bag.glob('*.mcap')):
        with open(file, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, _, decoded in reader.iter_decoded_messages():
                if channel.topic == names.BAG_GAPS:
                    gaps += [(status.hardware_id, float(
                        {v.key: v.value for v in status.values}['length_s']))
                        for status in decoded.status]
    return gaps


def write_figures(rows, path, notes=()):
    """Write the faults' figures as a markdown table at ``path``, ``notes`` below it."""
    keys = list(rows[0])
    lines = ['| ' + ' | '.join(keys) + ' |', '|' + '---|' * len(keys)]
    lines += ['| ' + ' | '.join(str(row[key]) for key in keys) + ' |' for row in rows]
    lines += [''] + [f'- {note}' for note in notes] if notes else []
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text('\n'.join(lines) + '\n')


def test_the_station_drives_across_the_link_and_the_robot_stays_safe_through_its_faults(
        hosts, tmp_path, record_property):
    state = tmp_path / 'robot_state.json'
    robot_log = open(tmp_path / 'robot.log', 'w')
    bringup = hosts.start('robot', [sys.executable, '-m', 'hexapod_compliance.cli', 'bringup',
                                    '--scenario', 'insertion', '--log-dir',
                                    str(tmp_path / 'logs')], robot_log)
    observer = hosts.start('robot', [sys.executable, '-c', OBSERVER,
                                     str(tmp_path / 'robot.json'), str(state)],
                           open(tmp_path / 'observer.log', 'w'))
    recorder = hosts.start('station', [
        sys.executable, '-m', 'hexapod_compliance.nodes.bag_recorder', '--ros-args',
        '-p', f'output:={tmp_path / "station_bag"}',
        '-p', 'topic_regex:=/insertion/state|/insertion/phase|/cmd_vel|/operator/heartbeat'],
        open(tmp_path / 'recorder.log', 'w'))
    operator = Operator(hosts, tmp_path, 'teleop', state)
    wait_for(lambda: robot_state(state).get('phase') == 'idle', 90.0, 'the robot graph')
    wait_for(lambda: (operator.press(' ') or True) and robot_state(state).get('commands', 0) > 5,
             60.0, "the station's /cmd_vel on the robot")
    start_y = robot_state(state)['y']
    faults = []

    def fault(name, key, inject, resume_s=4.0):
        """Drive along y holding ``key``: 3 s, through ``inject(fault)``, then ``resume_s``."""
        current = Fault(name)
        operator.hold(key, 3.0)
        current.begin = time.monotonic()
        inject(current, key)
        current.end = time.monotonic()
        operator.hold(key, resume_s)
        faults.append((current, resume_s))

    def link_down(current, key, seconds):
        down = time.monotonic()
        hosts.link(up=False)
        operator.hold(key, seconds)
        current.outages.append((down, time.monotonic()))
        hosts.link(up=True)

    def flap(current, key):
        for _ in range(5):
            link_down(current, key, 1.0)
            operator.hold(key, 1.0)

    def throttle(current, key):
        hosts.throttle('64kbit', latency='400ms')
        operator.hold(key, 10.0)
        hosts.throttle(None)

    fault('partition 5 s', 'a', lambda current, key: link_down(current, key, 5.0))
    fault('flapping: 1 s down, 1 s up, 10 s', 'd', flap)
    fault('throttled: tbf 64 kbit/s, 400 ms queue, 10 s', 'a', throttle)
    operator.press(' ')
    back_from = back_across(operator, state, start_y)
    restarts = start_insertion(operator, state)
    killed = Fault('teleop killed (SIGKILL) on the funnel, 6 s, then started again',
                   driving=False)
    killed.begin = time.monotonic()
    os.killpg(operator.process.pid, signal.SIGKILL)
    operator.process.wait()
    wait_robot(state, 6.0)
    killed.end = time.monotonic()
    killed.outages.append((killed.begin, killed.end))
    operator = Operator(hosts, tmp_path, 'teleop_again', state)
    wait_for(lambda: robot_state(state).get('operator') == 'present', 60.0,
             'the new teleop on the robot')
    rediscovered_s = time.monotonic() - killed.end
    killed.end = time.monotonic()                   # held until the operator is back
    wait_robot(state, 6.0)
    faults.append((killed, 6.0))
    partitioned_insertion = Fault('partition 5 s, inserting', driving=False)
    partitioned_insertion.begin = time.monotonic()
    hosts.link(up=False)
    wait_robot(state, 5.0)
    partitioned_insertion.end = time.monotonic()
    partitioned_insertion.outages.append((partitioned_insertion.begin, partitioned_insertion.end))
    hosts.link(up=True)
    wait_robot(state, 5.0)
    faults.append((partitioned_insertion, 5.0))
    phase_after = robot_state(state).get('phase')
    operator.press('q')
    for process in (operator.process, recorder, observer, bringup):
        process.send_signal(signal.SIGINT)
        process.wait(timeout=60)
    timeline = Timeline(json.loads((tmp_path / 'robot.json').read_text()))
    rows = [current.measure(timeline, resume_s) for current, resume_s in faults]
    walls = [sample[0] for sample in timeline.body]
    robot_silence_s = max(later - earlier for earlier, later in zip(walls, walls[1:]))
    gaps = station_gaps(tmp_path / 'station_bag')
    write_figures(rows, Path(__file__).parents[1] / 'test-results' / 'two_hosts.md', [
        f'the new teleop heard on the robot {rediscovered_s:.1f} s after it was started',
        f'the body driven back across the axis before the insertion from {back_from * 1000:.0f} '
        'mm off its start',
        f'insertions that aborted before the funnel and were started again: {restarts or "none"}',
        f"the robot's /body/odom on the robot: longest silence {robot_silence_s:.3f} s (wall)",
        "gaps in the station's bag: " + ', '.join(f'{topic} {length:.2f} s'
                                                  for topic, length in gaps)])
    record_property('faults', json.dumps(rows))
    record_property('new_teleop_heard_after_s', round(rediscovered_s, 1))
    record_property('robot_odom_longest_silence_s', round(robot_silence_s, 3))
    multicast = hosts.multicast_received()
    record_property('multicast_received', json.dumps(multicast))
    output = (tmp_path / 'robot.log').read_text()
    assert 'process(es) stopped' not in output, output
    assert multicast == {'robot': 0, 'station': 0}, f'multicast crossed the link: {multicast}'

    assert bringup.returncode == 0, output
    assert robot_silence_s < 1.0, "the robot's own loop stalled with the link"
    partitioned, flapping, throttled, station_killed, partitioned_inserting = rows
    for row in (partitioned, flapping, throttled):
        assert row['commands_after'] and row['moved_after_mm'] > 5.0, row
        assert row['peak_commanded_mps'] <= SPEED_MPS + 1e-4, row
        assert row['peak_mps'] <= 1.25 * SPEED_MPS, f'faster than the operator: {row}'
        assert row['moving_commands_in_outages'] == 0, f'commands crossed a link down: {row}'
        assert row['command_zero_after_s'] == '-' or \
            row['command_zero_after_s'] <= COMMAND_STOPS_WITHIN_S, row
    assert partitioned['command_zero_after_s'] != '-', 'the partition was too short'
    assert partitioned['operator_gone_seen'], partitioned
    assert partitioned['body_stands_after_s'] <= STANDS_AFTER_S, partitioned
    assert partitioned['drift_from_stands_mm'] == '-' or \
        partitioned['drift_from_stands_mm'] < 1000 * DRIFT_M, partitioned
    assert station_killed['operator_gone_seen'] and station_killed['insertion_held_seen'], \
        station_killed
    assert station_killed['phases'] == 'following', station_killed
    assert station_killed['drift_mm_per_s'] < HELD_CREEP_MM_PER_S, 'the held insertion moved on'
    assert station_killed['moved_after_mm'] > 5.0, 'the insertion did not go on'
    assert partitioned_inserting['operator_gone_seen'], partitioned_inserting
    assert partitioned_inserting['insertion_held_seen'], partitioned_inserting
    assert partitioned_inserting['phases'] in ('following', 'entry'), partitioned_inserting
    assert partitioned_inserting['drift_mm_per_s'] == '-' or \
        partitioned_inserting['drift_mm_per_s'] < HELD_CREEP_MM_PER_S, partitioned_inserting
    assert phase_after in ('following', 'entry', 'done'), phase_after
    assert any(topic == '/insertion/state' and length > 3.0 for topic, length in gaps), gaps
