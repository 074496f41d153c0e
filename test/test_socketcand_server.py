# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The simulator's socketcand server with python-can's own socketcand clients (no ROS)."""

import itertools
import socket
import threading
import time

import can
from hexapod_compliance.hardware.bus import BusSettings, open_bus
from hexapod_compliance.sim.socketcand_server import RAWMODE_SETTLE_S, SocketcandServer
import pytest

_channels = (f'socketcand-test-{i}' for i in itertools.count())


@pytest.fixture
def server():
    channel = next(_channels)
    server = SocketcandServer(channel)
    server.channel = channel
    yield server
    server.close()


def client(server):
    return open_bus(BusSettings('socketcand', port=server.port))


def received(bus, count, timeout=5.0):
    frames, end = [], time.monotonic() + timeout
    while len(frames) < count and time.monotonic() < end:
        message = bus.recv(timeout=0.05)
        if message is not None:
            frames.append(message)
    return frames


def test_a_client_joins_a_busy_bus_and_frames_go_both_ways(server):
    stop = threading.Event()

    def busy():                                  # the boards never pause for a handshake
        bus = can.Bus(interface='virtual', channel=server.channel)
        while not stop.is_set():
            bus.send(can.Message(arbitration_id=0x701, data=bytes(8), is_extended_id=False))
            time.sleep(0.0005)
        bus.shutdown()
    thread = threading.Thread(target=busy, daemon=True)
    thread.start()
    clients = []
    try:
        clients.extend(client(server) for _ in range(3))      # each gets its '< ok >' alone
        assert all(received(c, 5) for c in clients)
        time.sleep(0.1)
        clients[0].send(can.Message(arbitration_id=0x123, data=b'\x01\x02',
                                    is_extended_id=False))
        seen = [m for m in received(clients[1], 200) if m.arbitration_id == 0x123]
        assert seen and bytes(seen[0].data) == b'\x01\x02'
    finally:
        stop.set()
        thread.join()
        for c in clients:
            c.shutdown()


def test_an_outage_drops_every_client_and_the_server_returns_on_the_same_port(server):
    first = client(server)
    port = server.port
    server.interrupt(0.5)
    # python-can's client does not notice a closed connection: it reads silence (the driver
    # reopens after a silent second, the bus monitor opens a second connection beside it).
    assert received(first, 1, timeout=0.3) == []
    first.shutdown()
    time.sleep(0.6)
    again, other = client(server), client(server)
    assert server.port == port
    time.sleep(0.1)                                # a client hears the bus 50 ms after its ok
    again.send(can.Message(arbitration_id=0x124, data=b'\x07', is_extended_id=False))
    assert [m.arbitration_id for m in received(other, 1)] == [0x124]
    again.shutdown()
    other.shutdown()


def test_the_server_binds_to_loopback_only():
    with pytest.raises(ValueError, match='loopback'):
        SocketcandServer(next(_channels), host='0.0.0.0')


def test_an_outage_also_drops_a_client_still_in_its_handshake(server):
    """Registered after its rawmode settle, it outlived the outage (a bus monitor heard on)."""
    with socket.create_connection(('127.0.0.1', server.port), timeout=2.0) as raw:
        assert raw.recv(16) == b'< hi >'
        raw.sendall(b'< open vcan0 >')
        assert raw.recv(16) == b'< ok >'
        raw.sendall(b'< rawmode >')
        assert raw.recv(16) == b'< ok >'          # the server now settles before it registers
        server.interrupt(0.2)
        assert raw.recv(16) == b''                # dropped: end of stream
    time.sleep(RAWMODE_SETTLE_S + 0.05)
    assert server.clients == []
