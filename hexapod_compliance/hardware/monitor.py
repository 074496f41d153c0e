# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
A bus monitor: every frame on the CAN bus watched, as ``candump`` would, with checks.

:class:`BusMonitor` decodes what it is shown and keeps, per board node: the joint setpoints and
every one outside that board's joint limits (a *violation*: nothing may ever send one), the
states and faults its heartbeats report, the board commands sent, and the frames that could
not be decoded. :func:`watch` feeds it from a python-can bus in a thread (a ``socketcand``
client sees what every other client and the boards send), opening it again when it fails, and
opening a second one beside it when it falls silent. No ROS here.
"""

from collections import Counter
import threading
import time

import can
from hexapod_compliance.hardware import protocol
from hexapod_compliance.hardware.protocol import Frame, Function
import numpy as np

TOLERANCE_RAD = 1e-9
"""Slack on the limits for the float arithmetic of decoding (setpoints are whole LSBs)."""


class BusMonitor:
    """
    What went over the bus (see module docstring).

    Parameters
    ----------
    limits_by_node : dict
        ``{node: (3, 2) array of joint limits, rad}`` of the boards to check.

    """

    def __init__(self, limits_by_node):
        self.limits = {int(node): np.asarray(limits, dtype=float)
                       for node, limits in limits_by_node.items()}
        self.lock = threading.Lock()
        self.frames = 0
        self.undecodable = Counter()
        self.setpoint_times = {node: [] for node in self.limits}
        self.feedback_times = {node: [] for node in self.limits}
        """When each board's position feedback came: it counts the board's own time (a frame
        per feedback period), which stands still with a stalled simulator."""
        self.violations = []
        self.heartbeats = {node: [] for node in self.limits}
        self.commands = []
        self.reopened = []
        """When (monotonic s) :func:`watch` gave up a connection to the bus for a new one."""

    def observe(self, frame, now):
        """Take one frame seen at ``now`` (s)."""
        with self.lock:
            self.frames += 1
            try:
                message = protocol.decode(frame)
            except protocol.FrameError as error:
                self.undecodable[str(error).split(':')[0]] += 1
                return
            function, node = protocol.split_id(frame.arbitration_id)
            if function is Function.SETPOINT:
                self._setpoint(node, np.array(message.values), now)
            elif function is Function.FEEDBACK_POSITION:
                self.feedback_times.setdefault(node, []).append(now)
            elif function is Function.HEARTBEAT and node in self.heartbeats:
                self.heartbeats[node].append((now, message.state, message.faults))
            elif function is Function.COMMAND:
                self.commands.append((now, node, message.command))

    def _setpoint(self, node, values, now):
        self.setpoint_times.setdefault(node, []).append(now)
        limits = self.limits.get(node)
        if limits is None or np.any(values < limits[:, 0] - TOLERANCE_RAD) or \
                np.any(values > limits[:, 1] + TOLERANCE_RAD):
            self.violations.append((now, node, tuple(values)))

    def setpoints_between(self, node, start, end):
        """Return how many setpoints to ``node`` were seen in ``[start, end)``."""
        with self.lock:
            return sum(start <= t < end for t in self.setpoint_times.get(node, ()))

    def feedbacks_between(self, node, start, end):
        """Return how many position feedback frames ``node`` sent in ``[start, end)``."""
        with self.lock:
            return sum(start <= t < end for t in self.feedback_times.get(node, ()))

    def first_heartbeat(self, node, since, condition):
        """Return when ``node`` first reported ``condition(state, faults)`` after ``since``."""
        with self.lock:
            return next((t for t, state, faults in self.heartbeats[node]
                         if t >= since and condition(state, faults)), None)

    def board_state(self, node):
        """Return ``(time, state, faults)`` of the last heartbeat of ``node``, or None."""
        with self.lock:
            return self.heartbeats[node][-1] if self.heartbeats[node] else None


def watch(open_bus, monitor, stop, silence_s=1.0):
    """
    Show every frame of the bus ``open_bus()`` opens to ``monitor`` until ``stop`` is set.

    A bus that fails is closed and opened again. One silent for ``silence_s`` may have lost its
    server (python-can's socketcand client then reads nothing and raises nothing), or the boards
    may all be quiet (a simulator whose publish of ``/clock`` blocks in DDS): a second bus is
    opened beside it, and whichever hears a frame first is kept, the other closed: closing the
    first at once would lose the frames sent while the new one is set up (a driver's HOLD).
    The times a connection was given up are kept in :attr:`BusMonitor.reopened`.
    """
    bus = spare = None
    heard = time.monotonic()
    while not stop.is_set():
        try:
            if bus is None:
                bus, heard = open_bus(), time.monotonic()
            message = bus.recv(timeout=0.1)
            if message is not None and spare is not None:
                spare.shutdown()                     # the bus was quiet, this one hears again
                spare = None
            elif message is None and spare is not None:
                message = spare.recv(timeout=0.0)
                if message is not None:              # only the new one hears the bus
                    bus.shutdown()
                    bus, spare = spare, None
                    monitor.reopened.append(time.monotonic())
            elif message is None and time.monotonic() - heard > silence_s:
                spare = open_bus()
        except (can.CanError, OSError, TimeoutError):
            if _shut_down(bus, spare):
                monitor.reopened.append(time.monotonic())
            bus = spare = None
            stop.wait(0.2)
            continue
        if message is None or message.is_error_frame or message.is_remote_frame:
            continue
        heard = time.monotonic()
        monitor.observe(Frame(message.arbitration_id, bytes(message.data)), time.monotonic())
    _shut_down(bus, spare)


def _shut_down(*buses):
    """Shut down those of ``buses`` that are open (not None); return how many were."""
    opened = [bus for bus in buses if bus is not None]
    for bus in opened:
        bus.shutdown()
    return len(opened)


def start_watching(open_bus, monitor):
    """Run :func:`watch` in a daemon thread; return a function that stops it and waits."""
    stop = threading.Event()
    thread = threading.Thread(target=watch, args=(open_bus, monitor, stop), name='bus-monitor',
                              daemon=True)
    thread.start()

    def stop_watching():
        stop.set()
        thread.join(timeout=2.0)
    return stop_watching
