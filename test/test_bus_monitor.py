# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The bus monitor's watch over python-can socketcand clients of the simulator's server (no ROS).

A silent bus gets a second connection beside the first; the one that hears is kept.
"""

import itertools
import time

import can
from hexapod_compliance.hardware.bus import BusSettings, open_bus
from hexapod_compliance.hardware.monitor import BusMonitor, start_watching
from hexapod_compliance.hardware.protocol import BoardState, Heartbeat
from hexapod_compliance.locomotion.kinematics import JOINT_LIMITS
from hexapod_compliance.sim.socketcand_server import SocketcandServer
import pytest

_channels = (f'bus-monitor-test-{i}' for i in itertools.count())


@pytest.fixture
def server():
    channel = next(_channels)
    server = SocketcandServer(channel)
    server.board = can.Bus(interface='virtual', channel=channel)      # stands in for a board
    yield server
    server.board.shutdown()
    server.close()


def wait_for(condition, timeout_s, period_s=0.005):
    end = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < end:
        time.sleep(period_s)
    return condition()


def watched(server):
    """Start watching ``server``'s bus; return the monitor, the buses it opened, the stopper."""
    monitor, opened = BusMonitor({1: JOINT_LIMITS}), []

    def open_socketcand():
        opened.append(open_bus(BusSettings('socketcand', port=server.port)))
        return opened[-1]
    return monitor, opened, start_watching(open_socketcand, monitor)


def send_heartbeat(server, state):
    frame = Heartbeat(1, state).encode()
    server.board.send(can.Message(arbitration_id=frame.arbitration_id, data=frame.data,
                                  is_extended_id=False))


def test_a_quiet_bus_keeps_its_connection_and_loses_no_frame_to_a_new_ones_set_up(server):
    """A simulator stalled in DDS for a second: the boards were quiet, not the connection."""
    monitor, opened, stop_watching = watched(server)
    try:
        assert wait_for(lambda: len(opened) == 2, 5.0), 'no second connection to a silent bus'
        send_heartbeat(server, BoardState.HOLDING)     # the new one is not registered yet
        assert wait_for(lambda: monitor.board_state(1) is not None, 2.0), \
            'a frame sent while the second connection was set up was lost'
        assert wait_for(lambda: opened[1]._is_shutdown, 2.0), 'the second was kept open'
    finally:
        stop_watching()
    assert monitor.reopened == [] and monitor.board_state(1)[1] is BoardState.HOLDING


def test_a_connection_the_server_dropped_is_given_up_for_the_new_one(server):
    monitor, opened, stop_watching = watched(server)
    try:
        assert wait_for(lambda: len(opened) == 1, 5.0)
        server.interrupt(0.2)                # python-can's client reads silence, raises nothing
        assert wait_for(lambda: len(opened) == 2, 5.0)
        # The board beats on (a 20 ms period): the new connection hears the bus some time after
        # its ok, a beat sent before that is not heard.
        assert wait_for(lambda: send_heartbeat(server, BoardState.ENABLED) or
                        monitor.reopened, 2.0, period_s=0.02), 'the dropped connection was kept'
    finally:
        stop_watching()
    assert opened[0]._is_shutdown and monitor.board_state(1)[1] is BoardState.ENABLED
