# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
One factory for the CAN bus, keyed by the ``can_interface`` parameter.

* ``socketcan``: the robot's CAN controller (Linux SocketCAN, e.g. ``can0``);
* ``socketcand``: a socketcand server over TCP (here: the simulator's, on 127.0.0.1), for
  separate processes where no vcan exists;
* ``virtual``: python-can's in-process bus (:class:`InProcessBus`), for one-process runs and
  tests.

python-can's UDP multicast interface is not offered: its traffic leaves the machine.
"""

from dataclasses import dataclass
import logging
import queue
import time

import can
from can.interfaces.virtual import VirtualBus

INTERFACES = ('socketcan', 'socketcand', 'virtual')


@dataclass(frozen=True)
class BusSettings:
    """Where the bus is: interface, channel, bitrate, and the socketcand server's address."""

    interface: str = 'virtual'
    channel: str = 'hexapod_compliance'
    bitrate: int = 1_000_000
    host: str = '127.0.0.1'
    port: int = 29536

    def validated(self):
        """Return self, or raise :class:`ValueError` saying what is wrong."""
        if self.interface not in INTERFACES:
            raise ValueError(f'can_interface must be one of {INTERFACES}, got {self.interface!r}')
        if not self.channel:
            raise ValueError('can_channel must not be empty')
        if not 10_000 <= self.bitrate <= 1_000_000:
            raise ValueError(f'can_bitrate {self.bitrate} outside 10 kbit/s .. 1 Mbit/s')
        if not 0 < self.port < 65536:
            raise ValueError(f'socketcand port {self.port} outside 1..65535')
        return self


class InProcessBus(VirtualBus):
    """
    python-can's ``virtual`` bus, each reader given a new message with its own data.

    ``VirtualBus`` makes that copy with ``deepcopy``, 8 us a frame here; built field by field
    it takes 1.8 us, and the boards' thousands of frames a second pass through it. Buses of
    either class on one channel hear each other.
    """

    def send(self, msg, timeout=None):
        """Put a copy of ``msg`` in every other reader's queue (``VirtualBus.send``'s rules)."""
        self._check_if_open()
        timestamp = msg.timestamp if self.preserve_timestamps else time.time()
        all_sent = True
        for bus_queue in self.channel:
            if bus_queue is self.queue and not self.receive_own_messages:
                continue
            frame = can.Message(
                timestamp=timestamp, arbitration_id=msg.arbitration_id,
                is_extended_id=msg.is_extended_id, is_remote_frame=msg.is_remote_frame,
                is_error_frame=msg.is_error_frame, channel=self.channel_id, dlc=msg.dlc,
                data=bytes(msg.data), is_fd=msg.is_fd, is_rx=bus_queue is not self.queue,
                bitrate_switch=msg.bitrate_switch,
                error_state_indicator=msg.error_state_indicator)
            try:
                bus_queue.put(frame, block=True, timeout=timeout)
            except queue.Full:
                all_sent = False
        if not all_sent:
            raise can.CanOperationError('Could not send message to one or more recipients')


def open_bus(settings):
    """
    Open the bus described by ``settings`` (a :class:`BusSettings`).

    Raises :class:`can.CanError` or :class:`OSError` when the bus cannot be opened, so the
    caller can report and retry.
    """
    settings = settings.validated()
    if settings.interface == 'socketcand':
        # Partial TCP reads are normal; python-can warns about each one.
        logging.getLogger('can.interfaces.socketcand.socketcand').setLevel(logging.ERROR)
        return can.Bus(interface='socketcand', channel=settings.channel, host=settings.host,
                       port=settings.port)
    if settings.interface == 'socketcan':
        return can.Bus(interface='socketcan', channel=settings.channel,
                       bitrate=settings.bitrate)
    return InProcessBus(channel=settings.channel)


FRAME_BITS = 111
"""Bits of a classic frame with 8 data bytes and an 11-bit id, before stuffing."""
STUFFED_FRAME_BITS = 135
"""The same frame with worst-case bit stuffing."""


def bus_load(frames_per_second, bitrate, bits_per_frame=STUFFED_FRAME_BITS):
    """Return the fraction of the bus's capacity that ``frames_per_second`` use."""
    return frames_per_second * bits_per_frame / bitrate


FRAMES_PER_CYCLE = 6
"""Frames per board per control cycle: setpoint, 3 feedback (position, velocity, current),
2 force (force, moment)."""
HEARTBEAT_RATE_HZ = 10.0
MAX_BUS_LOAD = 0.6
"""A bus should run below this fraction of its capacity."""


def max_control_rate(boards, bitrate=1_000_000, frames_per_cycle=FRAMES_PER_CYCLE,
                     bits_per_frame=STUFFED_FRAME_BITS, heartbeat_rate_hz=HEARTBEAT_RATE_HZ,
                     max_load=MAX_BUS_LOAD):
    """
    Return the highest control rate (Hz) that ``boards`` boards support on one bus.

    ``boards * (frames_per_cycle * f + heartbeat) * bits_per_frame <= max_load * bitrate``.
    """
    frames_per_second = max_load * bitrate / bits_per_frame
    return (frames_per_second / boards - heartbeat_rate_hz) / frames_per_cycle
