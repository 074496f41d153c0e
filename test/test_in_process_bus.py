# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The in-process bus: python-can's virtual bus, each reader given a frame of its own."""

import itertools

import can
from hexapod_compliance.hardware.bus import BusSettings, InProcessBus, open_bus
from hypothesis import given, strategies as st
import pytest

_channels = (f'in-process-{n}' for n in itertools.count())


@given(identifier=st.integers(0, 0x7FF), data=st.binary(min_size=0, max_size=8))
def test_every_reader_gets_the_frame_as_sent_in_a_copy_of_its_own(identifier, data):
    channel = next(_channels)
    sender = InProcessBus(channel=channel)
    readers = [InProcessBus(channel=channel), can.Bus(interface='virtual', channel=channel)]
    try:
        sent = can.Message(arbitration_id=identifier, data=data, is_extended_id=False)
        sender.send(sent)
        received = [reader.recv(timeout=1.0) for reader in readers]
        assert sender.recv(timeout=0.0) is None              # not its own frames
        for frame in received:
            assert (frame.arbitration_id, bytes(frame.data), frame.dlc) == \
                (identifier, data, len(data))
            assert frame.is_rx and frame.channel == channel and frame is not sent
        if data:
            received[0].data[0] ^= 0xFF                      # one reader's frame is its own
            assert bytes(received[1].data) == data and bytes(sent.data) == data
    finally:
        for bus in [sender, *readers]:
            bus.shutdown()


def test_python_cans_virtual_bus_reaches_it_and_the_factory_opens_it():
    channel = next(_channels)
    plain = can.Bus(interface='virtual', channel=channel)
    bus = open_bus(BusSettings('virtual', channel=channel))
    try:
        assert isinstance(bus, InProcessBus)
        plain.send(can.Message(arbitration_id=0x101, data=b'\x01\x02', is_extended_id=False))
        assert bytes(bus.recv(timeout=1.0).data) == b'\x01\x02'
    finally:
        plain.shutdown()
        bus.shutdown()


def test_a_full_reader_or_a_shut_bus_refuses_the_frame_with_an_error():
    channel = next(_channels)
    sender, reader = InProcessBus(channel=channel), InProcessBus(channel=channel, rx_queue_size=1)
    frame = can.Message(arbitration_id=0x20, data=b'\x00', is_extended_id=False)
    try:
        sender.send(frame)
        with pytest.raises(can.CanOperationError, match='one or more recipients'):
            sender.send(frame, timeout=0.01)
        assert reader.recv(timeout=0.0) is not None          # the first frame is kept
    finally:
        sender.shutdown()
        reader.shutdown()
    with pytest.raises(can.CanOperationError):
        sender.send(frame)
