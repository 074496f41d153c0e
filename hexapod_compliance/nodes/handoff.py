# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Hand work from a node's worker thread (the driver's CAN receive) to the node's executor.

A worker that published itself held the GIL inside a DDS write: when that write stalled (readers
going away at shutdown) the main thread could not run its SIGINT handler and the node hung until
killed (seen in CI, stacks by SIGUSR1). So workers never publish, nor log (a log is published on
``/rosout``): they ``post`` the call, and a guard condition makes the executor run it on its own
thread. Post a method of the node that logs, never ``get_logger().info`` itself: rclpy ties a log
call's severity and throttling to the line it is made from, here one line for every post.
"""

import collections
import threading

CAPACITY = 256
"""Calls kept while the executor is busy; beyond that the oldest is dropped (and counted)."""


class ExecutorHandoff:
    """Queue calls from any thread; the node's executor makes them, in order."""

    def __init__(self, node, capacity=CAPACITY):
        self._pending = collections.deque()
        self._capacity = capacity
        self._lock = threading.Lock()
        self.dropped = 0
        self._guard = node.create_guard_condition(self._drain)

    def post(self, function, *args, **kwargs):
        """Queue ``function(*args, **kwargs)`` and wake the executor (never blocks on DDS)."""
        with self._lock:
            if len(self._pending) >= self._capacity:
                self._pending.popleft()
                self.dropped += 1
            self._pending.append((function, args, kwargs))
        self._guard.trigger()

    def _drain(self):
        while True:
            with self._lock:
                if not self._pending:
                    return
                function, args, kwargs = self._pending.popleft()
            function(*args, **kwargs)
