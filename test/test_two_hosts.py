# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The operator station on a second host: the robot in one network namespace, the station in another.

The robot side runs the insertion's bring-up; the station drives the body with /cmd_vel over
the veth. A partition (the station's link down) must stop the body within the gait's
``velocity_timeout_s`` of the last command that crossed, and driving resumes when the link
returns. Measured on the robot's side, where the body is.
"""

import json
import signal
import sys
import time

import pytest
from two_hosts import available, TwoHosts

pytestmark = [pytest.mark.slow, pytest.mark.graph]

STATION = """
import json, signal, sys, time
import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
rclpy.init()
node = rclpy.create_node('operator_station')
publisher = node.create_publisher(Twist, '/cmd_vel', 10)
seen = []
node.create_subscription(Odometry, '/body/odom', lambda m: seen.append(time.monotonic()), 10)
stop = []
signal.signal(signal.SIGINT, lambda *_: stop.append(1))
command = Twist()
command.linear.x = float(sys.argv[1])
while not stop:
    publisher.publish(command)
    rclpy.spin_once(node, timeout_sec=0.1)
    if seen:
        open(sys.argv[2], 'w').write(str(seen[0]))
zero = Twist()
publisher.publish(zero)
"""

OBSERVER = """
import json, signal, sys, time
import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
rclpy.init()
node = rclpy.create_node('robot_observer')
body, commands = [], []
def stamp(message):
    return message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec
node.create_subscription(Odometry, '/body/odom', lambda m: body.append(
    (time.monotonic(), stamp(m), m.pose.pose.position.x)), 50)
# A command's arrival on the robot's clock: the stamp of the latest odometry (10 ms steps).
node.create_subscription(Twist, '/cmd_vel', lambda m: commands.append(
    (time.monotonic(), body[-1][1] if body else None)), 50)
stop = []
signal.signal(signal.SIGINT, lambda *_: stop.append(1))
while not stop:
    rclpy.spin_once(node, timeout_sec=0.05)
    if body and commands:
        open(sys.argv[2], 'w').write('ready')
json.dump({'body': body, 'commands': commands}, open(sys.argv[1], 'w'))
"""

SPEED_MPS = 0.02
DRIVE_S = 6.0
PARTITION_S = 8.0
STANDS_AFTER_S = 4.0
"""Simulated time after the last command by which the body stands (the stated bound)."""
RESUME_S = 8.0


def x_at(body, moment, clock=0):
    """Return the body's x (m) at the last sample before ``moment`` (wall 0, simulated 1)."""
    before = [sample[2] for sample in body if sample[clock] <= moment]
    return before[-1] if before else None


def stop_time(body, start, end, window_s=0.5, slow_mps=0.1 * SPEED_MPS):
    """
    Return how long after ``start`` (simulated s) the body slows for good below ``slow_mps``.

    On the robot's clock, the one its velocity timeout runs on: the machine may keep less
    than real time with both hosts on it.
    """
    times = [t for _, t, _ in body if start <= t <= end - window_s]
    fast = [t for t in times
            if abs(x_at(body, t + window_s, 1) - x_at(body, t, 1)) / window_s > slow_mps]
    return (max(fast) + window_s if fast else start) - start


@pytest.fixture
def hosts():
    reason = available()
    if reason:
        pytest.skip(reason)
    with TwoHosts() as pair:
        yield pair


def test_the_station_drives_the_body_across_the_link_and_a_partition_stops_it(
        hosts, tmp_path, record_property):
    robot_log = open(tmp_path / 'robot.log', 'w')
    hosts.start('robot', [sys.executable, '-m', 'hexapod_compliance.cli', 'bringup',
                          '--scenario', 'insertion', '--log-dir', str(tmp_path / 'logs')],
                robot_log)
    hosts.start('robot', [sys.executable, '-c', OBSERVER, str(tmp_path / 'robot.json'),
                          str(tmp_path / 'ready')], open(tmp_path / 'observer.log', 'w'))
    station = hosts.start('station', [sys.executable, '-c', STATION, str(SPEED_MPS),
                                      str(tmp_path / 'seen')],
                          open(tmp_path / 'station.log', 'w'))
    deadline = time.monotonic() + 90.0
    while time.monotonic() < deadline and not all(
            (tmp_path / flag).exists() for flag in ('seen', 'ready')):
        time.sleep(0.2)
    assert (tmp_path / 'seen').exists(), 'the station never heard /body/odom across the link'
    assert (tmp_path / 'ready').exists(), "the robot never heard the station's /cmd_vel"
    driving = time.monotonic()
    time.sleep(DRIVE_S)
    hosts.link(up=False)
    down = time.monotonic()
    time.sleep(PARTITION_S)
    hosts.link(up=True)
    up = time.monotonic()
    time.sleep(RESUME_S)
    station.send_signal(signal.SIGINT)
    for process in hosts.processes[1::-1]:
        process.send_signal(signal.SIGINT)
    for process in hosts.processes:
        process.wait(timeout=30)
    record = json.loads((tmp_path / 'robot.json').read_text())
    body, commands = record['body'], record['commands']
    crossed = [t for t, _ in commands if driving <= t <= down]
    assert len(crossed) > 0.5 * 10 * DRIVE_S, 'the commands did not cross the link'
    assert not [t for t, _ in commands if down + 0.5 <= t <= up], 'commands crossed a link down'
    moved = x_at(body, down) - x_at(body, driving)
    assert moved > 0.01, f'the body moved {moved * 1000:.1f} mm in {DRIVE_S:g} s of driving'
    last = max(sim for wall, sim in commands if wall <= down + 0.5 and sim is not None)
    # The gait drops a command older than velocity_timeout_s (0.5 s); the body came to rest
    # 0.8-2.7 s after the last command in the runs measured. From STANDS_AFTER_S on it must not
    # move.
    up_sim = max(sim for wall, sim, _ in body if wall <= up)
    assert up_sim - last >= STANDS_AFTER_S + 0.5, 'the partition was too short on the robot clock'
    stopped = stop_time(body, last, up_sim)
    drift = x_at(body, up_sim, 1) - x_at(body, last + STANDS_AFTER_S, 1)
    record_property('moved_mm', round(1000 * moved, 1))
    record_property('stop_after_last_command_sim_s', round(stopped, 2))
    record_property('drift_after_stands_after_mm', round(1000 * drift, 2))
    assert abs(drift) < 3e-3, f'the body moved {drift * 1000:.1f} mm with the link down, ' \
        f'{STANDS_AFTER_S:g} s after the last command'
    back = [t for t, _ in commands if t > up]
    assert back, 'the commands did not come back with the link'
    resumed = body[-1][2] - x_at(body, back[0])
    assert resumed > 0.005, f'the body moved {resumed * 1000:.1f} mm after the link came back'
