# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The driver's connection to the CAN bus: opened when needed, reopened with backoff when lost.

A bus is lost when a send or a receive fails, or when no frame came for ``silence_s`` (every
board silent: a dead socketcand peer, an unplugged cable). The link then closes it and opens it
again on the next :meth:`BusLink.receive`, waiting ``backoff`` after each failed open (0.2 s,
doubling to 5 s): a bus that is gone is not hammered. The ``leg_driver`` node calls
:meth:`BusLink.receive` from its bus thread; the lockstep run calls it until nothing is pending.
Thread-safe: one thread receives, any thread sends. No ROS here.
"""

import threading
import time

import can
from hexapod_compliance.hardware.bus import open_bus
from hexapod_compliance.hardware.protocol import Frame

FIRST_BACKOFF_S = 0.2
"""Wait after the first failed open; doubled after each further one."""
MAX_BACKOFF_S = 5.0
"""The longest wait between two opens."""
IDLE_RETURN_S = 0.001
"""A receive that returns nothing sooner than this (a closed socketcand peer returns at once)
is followed by a sleep of IDLE_SLEEP_S, so the bus thread does not spin."""
IDLE_SLEEP_S = 0.005
BUS_ERRORS = (can.CanError, OSError, ValueError)
"""What python-can raises on a bus that failed (ValueError: a socketcand reply it cannot
parse)."""


class BusLink:
    """
    One CAN bus with reopen and backoff (see module docstring).

    Parameters
    ----------
    settings : hexapod_compliance.hardware.bus.BusSettings
    silence_s : float
        Seconds without any frame after which the bus counts as lost (settable).
    on_event : callable(str, str), optional
        Told ``('open', channel info)``, ``('lost', reason)`` and ``('malformed', what)`` (an
        error, remote or extended frame: not the boards' protocol, skipped), e.g. to log and
        count them.
    clock : callable() -> float
        Monotonic seconds (``time.monotonic``; the lockstep run passes simulated time).
    sleep : callable(float)
        What waits out a backoff (``time.sleep``).

    """

    def __init__(self, settings, silence_s=1.0, on_event=None, clock=time.monotonic,
                 sleep=time.sleep):
        self.settings = settings.validated()
        self.silence_s = float(silence_s)
        self.on_event = on_event or (lambda kind, detail: None)
        self.clock, self.sleep = clock, sleep
        self.lock = threading.Lock()
        self.bus = None
        self.status = 'opening'
        self.errors = 0
        self.reopens = 0
        self.last_error = ''
        self.backoff = FIRST_BACKOFF_S
        self.last_frame = None

    @property
    def is_open(self):
        return self.bus is not None

    def ensure_open(self):
        """Open the bus if it is closed; return True if it is open (else back off)."""
        if self.bus is not None:
            return True
        try:
            bus = open_bus(self.settings)
        except (can.CanError, OSError) as error:          # TimeoutError is an OSError
            self.errors += 1
            self.last_error = f'cannot open bus: {error}'
            self.status = 'lost'
            self.sleep(self.backoff)
            self.backoff = min(2.0 * self.backoff, MAX_BACKOFF_S)
            return False
        with self.lock:
            self.bus, self.status = bus, 'open'
        self.last_frame = self.clock()
        self.backoff = FIRST_BACKOFF_S
        self.on_event('open', str(bus.channel_info))
        return True

    def receive(self, timeout_s):
        """
        Return the next data frame as a :class:`Frame`, or None.

        None when the bus is closed (after one attempt to open it), was lost now, or gave no
        frame of the boards' protocol within ``timeout_s``.
        """
        if not self.ensure_open():
            return None
        while True:
            started = time.monotonic()
            try:
                message = self.bus.recv(timeout=timeout_s)
            except BUS_ERRORS as error:
                self.lose(f'receive failed: {error}')
                return None
            now = self.clock()
            if message is None:
                if timeout_s > 0.0 and time.monotonic() - started < IDLE_RETURN_S:
                    self.sleep(IDLE_SLEEP_S)
                if now - self.last_frame > self.silence_s:
                    self.lose(f'no frame from any board for {self.silence_s} s')
                return None
            self.last_frame = now
            if not (message.is_error_frame or message.is_remote_frame or
                    message.is_extended_id):
                return Frame(message.arbitration_id, bytes(message.data))
            self.on_event('malformed', f'{message}')

    def send(self, frames):
        """Send ``frames`` in order if the bus is open; a failed send loses it. Return success."""
        with self.lock:
            bus = self.bus
            if bus is None:
                return False
            try:
                for frame in frames:
                    bus.send(can.Message(arbitration_id=frame.arbitration_id, data=frame.data,
                                         is_extended_id=False))
            except BUS_ERRORS as error:
                failure = str(error)
            else:
                return True
        self.lose(f'send failed: {failure}')
        return False

    def lose(self, reason):
        """Close the bus for ``reason``; the next :meth:`receive` opens it again."""
        with self.lock:
            bus, self.bus = self.bus, None
            self.status = 'lost'
        self.errors += 1
        self.reopens += 1
        self.last_error = reason
        self.on_event('lost', reason)
        if bus is not None:
            try:
                bus.shutdown()
            except BUS_ERRORS:
                pass

    def close(self):
        """Shut the bus down for good (the link may be opened again by :meth:`receive`)."""
        with self.lock:
            bus, self.bus = self.bus, None
            self.status = 'closed'
        if bus is not None:
            bus.shutdown()
