# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The bring-up: starts every node, says where the logs are, stops cleanly, leaves no orphan."""

import os
from pathlib import Path
import signal
import socket
import subprocess
import sys
import time

from conftest import fresh_ros_domain
from hexapod_compliance.bringup import LAYOUTS, NODES, stop_processes
from hexapod_compliance.nodes.runner import (
    DDS_PROFILE, DDS_PROFILE_VARIABLE, EXECUTOR_ENVIRONMENT, process_executor,
    spin_until_stopped)
from hexapod_compliance.resources import resource_path
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

pytestmark = [pytest.mark.graph, pytest.mark.slow]


def children_of(pid):
    """Return the PIDs whose parent is ``pid`` (from /proc)."""
    found = []
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / 'stat').read_text().rsplit(')', 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    state = (Path('/proc') / str(pid) / 'stat').read_text().rsplit(')', 1)[1].split()[0]
    return state != 'Z'


def start(tmp_path, *arguments):
    """Start a bring-up as a terminal would: the leader of a process group of its own."""
    command = [sys.executable, '-m', 'hexapod_compliance.cli', 'bringup', '--scenario',
               'rig_sand', '--log-dir', str(tmp_path), *arguments]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            process_group=0)


def wait_until_in_the_graph(names, timeout=60.0):
    """
    Wait until every node in ``names`` is in the ROS graph; return whether they all came.

    A signal sent before a node process is up may be lost in its start-up (the ROS wheels
    re-exec Python once), so the tests stop a graph only once it is up; on a loaded machine
    that takes longer than any fixed wait.
    """
    context = rclpy.context.Context()
    rclpy.init(context=context)
    probe = rclpy.create_node('bringup_probe', context=context)
    try:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if set(names) <= set(probe.get_node_names()):
                return True
            time.sleep(0.2)
        return False
    finally:
        probe.destroy_node()
        rclpy.shutdown(context=context)


def wait_for_children(process, count, timeout=30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        children = children_of(process.pid)
        if len(children) >= count:
            return children
        time.sleep(0.2)
    raise AssertionError(f'only {children_of(process.pid)} started')


def test_the_bring_up_keeps_a_users_discovery_settings_and_keeps_local_without_them():
    from hexapod_compliance.dds_environment import keep_user_discovery
    users = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF', 'ROS_STATIC_PEERS': '10.1.2.3'}
    assert keep_user_discovery(dict(users)) == users
    assert keep_user_discovery({'ROS_STATIC_PEERS': '10.1.2.3'}) == {
        'ROS_STATIC_PEERS': '10.1.2.3', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    assert keep_user_discovery({'ROS_AUTOMATIC_DISCOVERY_RANGE': ''})[
        'ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


@pytest.mark.parametrize('layout', ['grouped', 'nodes'])
def test_ctrl_c_stops_every_process_cleanly(tmp_path, layout):
    fresh_ros_domain()                                 # the bring-up's nodes are its own
    processes = LAYOUTS[layout]
    bringup = start(tmp_path, '--layout', layout)
    children = wait_for_children(bringup, len(processes))
    assert wait_until_in_the_graph(NODES), 'the graph did not come up'
    time.sleep(1.0)                                    # and let it run
    os.killpg(bringup.pid, signal.SIGINT)              # a terminal's Ctrl-C: the whole group
    output, _ = bringup.communicate(timeout=60)
    assert bringup.returncode == 0, output
    assert f'{len(NODES)} nodes in {len(processes)} processes ({layout}:' in output
    assert 'stopped: ' + ', '.join(f'{name} (0)' for name in processes) in output
    assert f'logs in {tmp_path}' in output
    assert f'DDS discovery of every node: ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}, ' \
        'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS_STATIC_PEERS=' in output
    profile = os.environ.get(DDS_PROFILE_VARIABLE) or str(resource_path(DDS_PROFILE))
    assert f'{DDS_PROFILE_VARIABLE}={profile}' in output      # a user's profile wins
    assert not [pid for pid in children if alive(pid)]
    for name in processes:
        assert (tmp_path / f'{name}.log').exists()
    driver_log = 'hardware' if layout == 'grouped' else 'leg_driver'
    assert 'CAN bus open' in (tmp_path / f'{driver_log}.log').read_text()


STOPPING_PROCESS = """
import signal, sys, time
def stop(*_):
    with open(sys.argv[1], 'a') as log:
        log.write(sys.argv[2] + ' asked\\n')
    time.sleep(0.3)                                    # a node's shutdown takes a while
    with open(sys.argv[1], 'a') as log:
        log.write(sys.argv[2] + ' stopped\\n')
    sys.exit(0)
signal.signal(signal.SIGINT, stop)
print('ready', flush=True)
while True:
    time.sleep(0.05)
"""


def test_processes_are_stopped_one_at_a_time_the_last_started_first(tmp_path):
    log = tmp_path / 'stops.log'
    processes = {name: subprocess.Popen([sys.executable, '-c', STOPPING_PROCESS, str(log), name],
                                        stdout=subprocess.PIPE, text=True)
                 for name in ('sim', 'driver', 'controller')}
    for process in processes.values():
        assert process.stdout.readline() == 'ready\n'
        process.stdout.close()
    assert stop_processes(processes) == {'sim': 0, 'driver': 0, 'controller': 0}
    assert log.read_text().split('\n') == [
        'controller asked', 'controller stopped', 'driver asked', 'driver stopped',
        'sim asked', 'sim stopped', '']


def test_nodes_do_not_outlive_a_killed_bring_up(tmp_path):
    bringup = start(tmp_path, '--layout', 'nodes')
    children = wait_for_children(bringup, len(NODES))
    bringup.kill()                                     # SIGKILL: no chance to clean up
    bringup.wait()
    end = time.monotonic() + 15.0
    while time.monotonic() < end and any(alive(pid) for pid in children):
        time.sleep(0.2)
    assert not [pid for pid in children if alive(pid)]


def test_composed_graph_runs_in_one_process_and_stops(tmp_path):
    composed = start(tmp_path, '--layout', 'composed', '--duration', '6')
    output, _ = composed.communicate(timeout=60)
    assert composed.returncode == 0, output
    assert f'{len(NODES)} nodes composed in one process' in output


@pytest.mark.parametrize('choice, executor', [
    (None, 'EventsExecutor'), ('events', 'EventsExecutor'),
    ('single', 'SingleThreadedExecutor')])
def test_a_node_process_spins_on_the_executor_its_environment_names(monkeypatch, choice,
                                                                    executor):
    if choice is not None:
        monkeypatch.setenv(EXECUTOR_ENVIRONMENT, choice)
    else:
        monkeypatch.delenv(EXECUTOR_ENVIRONMENT, raising=False)
    rclpy.init()
    try:
        assert type(process_executor()).__name__ == executor
        monkeypatch.setenv(EXECUTOR_ENVIRONMENT, 'multi')
        with pytest.raises(ValueError, match="'multi': expected events or single"):
            process_executor()
    finally:
        rclpy.try_shutdown()


HUNG_NODE = """
import ctypes
from hexapod_compliance.nodes.runner import run
from rclpy.node import Node


class HungNode(Node):
    NAME = 'hung_node'
    PARAMETERS = []

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.create_timer(0.2, self.stall)

    def stall(self):
        # A C call that never returns and keeps the GIL, as the stuck DDS write did: a mutex
        # locked twice (no signal interrupts pthread_mutex_lock; zeros are glibc's initializer).
        mutex, libc = ctypes.create_string_buffer(64), ctypes.PyDLL(None)
        libc.pthread_mutex_lock(mutex)
        print('stalling', flush=True)
        libc.pthread_mutex_lock(mutex)


run(HungNode)
"""


def test_a_node_stuck_in_a_call_that_keeps_the_gil_prints_its_stacks_and_exits():
    """Its SIGINT handler cannot run; faulthandler's watchdog thread needs no GIL."""
    environment = dict(os.environ, HEXAPOD_COMPLIANCE_HANG_EXIT_S='2.0')
    hung = subprocess.Popen([sys.executable, '-c', HUNG_NODE], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=environment)
    try:
        assert hung.stdout.readline() == 'stalling\n'
        stalled = time.monotonic()
        hung.send_signal(signal.SIGINT)                  # not handled: no Python runs
        _, errors = hung.communicate(timeout=20)
    finally:
        hung.kill()
    assert hung.returncode == 1
    assert time.monotonic() - stalled < 10.0
    assert 'Timeout (0:00:02)!' in errors and 'in stall' in errors, errors


def test_a_process_stops_every_nodes_threads_before_it_releases_its_executor_or_any_node():
    """
    Threads first, the first made first; then the executor; then the nodes, the last made first.

    A simulator stepping flat out keeps the GIL: beside it, the teardown took seconds.
    """
    events = []

    class Recorded(Node):
        def destroy_node(self):
            events.append(('destroy', self.get_name()))
            super().destroy_node()

    class Threaded(Recorded):
        def stop_threads(self):
            events.append(('stop', self.get_name()))

    class RecordedExecutor(SingleThreadedExecutor):
        def shutdown(self, *arguments, **keywords):
            events.append(('shutdown', 'executor'))
            return super().shutdown(*arguments, **keywords)

    def named(base, name):
        return type(name, (base,), {'__init__': lambda self, **options: base.__init__(
            self, name, **options)})
    rclpy.init()
    try:
        spin_until_stopped([named(Threaded, 'simulator'), named(Recorded, 'plain'),
                            named(Threaded, 'driver')], keep_going=lambda nodes: False,
                           executor_for=lambda context: RecordedExecutor(context=context))
    finally:
        rclpy.try_shutdown()
    assert events == [('stop', 'simulator'), ('stop', 'driver'), ('shutdown', 'executor'),
                      ('destroy', 'driver'), ('destroy', 'plain'), ('destroy', 'simulator')]


def test_the_bring_up_prints_when_the_machine_cannot_keep_the_simulators_pace(tmp_path):
    """An unreachable pace (--set, the command line's override) is printed, with the factor."""
    fresh_ros_domain()
    with socket.create_server(('127.0.0.1', 0)) as probe:      # a port no other run holds
        port = probe.getsockname()[1]
    bringup = start(tmp_path, '--duration', '15', '--set', 'sim_hardware:real_time_factor=500',
                    '--set', f'socketcand_port={port}')
    output, _ = bringup.communicate(timeout=90)
    assert bringup.returncode == 0, output
    [warning] = [line for line in output.splitlines() if 'sim_hardware: simulation' in line]
    assert 'WARN' in warning and 'cannot keep up' in warning and 'target 500' in warning


@pytest.mark.parametrize('arguments, reason', [
    (('--set', 'sim_hardware:no_such_parameter=1'),
     'no_such_parameter: not a parameter of sim_hardware'),
    (('--scenario', 'rig_nowhere'), "no scenario 'rig_nowhere'; scenarios: [")])
def test_a_bad_override_or_scenario_is_refused_before_any_node_starts(tmp_path, arguments,
                                                                      reason):
    bringup = start(tmp_path, *arguments)
    output, _ = bringup.communicate(timeout=60)
    assert bringup.returncode == 2
    assert reason in output and 'Traceback' not in output
    assert not list(tmp_path.glob('*.log'))
