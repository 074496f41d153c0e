# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The ``main()`` of every node: ``--help`` lists the parameters, then spin until stopped."""

import argparse
import ctypes
import faulthandler
import importlib
import math
import os
import signal
import sys
import threading
import time

from hexapod_compliance.nodes.rejoin import REJOINS
from hexapod_compliance.resources import resource_path
import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
try:                                 # rclpy.experimental: in the Jazzy wheels used here (7.1.6)
    from rclpy.experimental import EventsExecutor
except ImportError:                  # an older rclpy: every process spins single-threaded
    EventsExecutor = None
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args


def parameter_help(specs):
    """Format parameter specs as help text: name, default, range or choices, description."""
    lines = ['parameters (set with --ros-args -p NAME:=VALUE or --params-file FILE):']
    for spec in specs:
        allowed = f' [{spec.low}, {spec.high}]' if spec.low is not None else ''
        allowed += f' one of {", ".join(spec.choices)}' if spec.choices else ''
        fixed = ' (read-only at run time)' if spec.read_only else ''
        lines.append(f'  {spec.name} = {spec.default!r}{allowed}{fixed}\n      {spec.description}')
    return '\n'.join(lines)


SHUTDOWN_GRACE_S = 5.0
"""Longest a node may take to stop once asked (the bring-up waits 10 s before it kills)."""
HANG_EXIT_S = 8.0
"""A spin loop that has not come round for this long is a hung process: it prints every
thread's stack and exits with status 1."""
HANG_EXIT_ENVIRONMENT = 'HEXAPOD_COMPLIANCE_HANG_EXIT_S'
"""Overrides :data:`HANG_EXIT_S`; 0 turns the watchdog off (under a debugger, say)."""
REARM_S = 1.0
PR_SET_PDEATHSIG = 1
PARENT_ENVIRONMENT = 'HEXAPOD_COMPLIANCE_PARENT_PID'
"""Set by the bring-up to its PID (``hexapod_compliance.bringup``)."""


def die_with_parent():
    """Ask for SIGTERM when the parent dies, if a bring-up started this process (Linux)."""
    parent = os.environ.get(PARENT_ENVIRONMENT)
    if not parent or not sys.platform.startswith('linux'):
        return
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != int(parent):            # the parent died before the request was made
        sys.exit(0)


class HangWatchdog:
    """
    Exit a process whose spin loop stopped coming round (see :data:`HANG_EXIT_S`).

    A thread stuck in a C call that keeps the GIL (a DDS write that does not return) leaves
    the process running no Python at all, its signal handlers included. faulthandler's timer
    runs in a thread of its own that needs no GIL: it prints the stacks and calls ``_exit(1)``
    (the boards hold on their own timeout; a supervisor may start the node again).
    """

    def __init__(self, seconds=None):
        if seconds is None:
            seconds = float(os.environ.get(HANG_EXIT_ENVIRONMENT, HANG_EXIT_S))
        self.seconds = seconds
        self.armed_at = -math.inf

    def alive(self):
        """Push the deadline back (at most every REARM_S: each arming starts a thread)."""
        now = time.monotonic()
        if self.seconds > 0.0 and now - self.armed_at >= REARM_S:
            faulthandler.dump_traceback_later(self.seconds, exit=True)
            self.armed_at = now

    def stopping(self, grace=SHUTDOWN_GRACE_S):
        """Give the shutdown ``grace`` seconds from now."""
        if self.seconds > 0.0:
            faulthandler.dump_traceback_later(grace, exit=True)

    def cancel(self):
        """Stop watching (the process ends normally)."""
        faulthandler.cancel_dump_traceback_later()


EXECUTOR_ENVIRONMENT = 'HEXAPOD_COMPLIANCE_EXECUTOR'
"""``events`` (the default, where rclpy has it) or ``single``: what a node process spins on."""
DEFAULT_EXECUTOR = 'events' if EventsExecutor is not None else 'single'
EXECUTORS = ('events', 'single')


def make_executor(choice, context=None):
    """
    Return an executor on ``context``: ``events`` (rclpy's EventsExecutor) or ``single``.

    rclpy's SingleThreadedExecutor rebuilds its wait set in Python on every wake-up, which
    costs more with every subscription, publisher (their QoS event handlers) and service of
    the node; the EventsExecutor queues events in C++. Measured here on a node with 12
    subscriptions and 12 publishers, a timer's wake-up cost 820 us on the first and 130 us on
    the second (docs/decisions.md): the graph's own floor, relays that compute nothing,
    saturated the two cores on the first.
    """
    if choice not in EXECUTORS:
        raise ValueError(f'executor {choice!r}: expected {" or ".join(EXECUTORS)}')
    if choice == 'events' and EventsExecutor is not None:
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def process_executor(context=None):
    """Return a node process's executor: ``$HEXAPOD_COMPLIANCE_EXECUTOR``, else the default."""
    return make_executor(os.environ.get(EXECUTOR_ENVIRONMENT, DEFAULT_EXECUTOR), context)


def spin_until_stopped(node_classes, keep_going, grace=SHUTDOWN_GRACE_S, started=None,
                       executor_for=process_executor, args=None):
    """
    Make ``node_classes``' nodes, spin them while ``keep_going(nodes)``; rejoin when one asks.

    Each class is called with Node's ``context`` and ``parameter_overrides`` keywords; the
    executor is ``executor_for(context)``'s. ``started(nodes)`` is called once they all exist.
    A node whose ``rejoin.requested`` is set (:mod:`hexapod_compliance.nodes.rejoin`) has them
    all made again on a new context (rclpy initialised with ``args``, as the default context
    was), each with its parameters as they were. At the end the nodes' threads are stopped,
    the executor shut down and released and the nodes destroyed (:func:`tear_down`), and only
    then is the context shut down, so nothing runs on a context being torn down. A spin loop
    stalled for HANG_EXIT_S, or a shutdown longer than ``grace``, prints every stack and exits
    with status 1 (:class:`HangWatchdog`).
    """
    context, parameters, placeholder = rclpy.get_default_context(), {}, None
    watchdog = HangWatchdog()
    while True:
        nodes, executor, reason, joined = [], executor_for(context), None, None
        try:
            for node_class in node_classes:
                nodes.append(node_class(context=context,
                                        parameter_overrides=parameters.get(node_class, [])))
                executor.add_node(nodes[-1])
            if placeholder is not None:
                placeholder.destroy_node()
            if started is not None:
                started(nodes)
                started = None
            while context.ok() and keep_going(nodes) and reason is None:
                watchdog.alive()
                executor.spin_once(timeout_sec=0.1)
                reason = rejoin_reason(nodes)
            if reason is not None:
                joined = new_participant(args)
                parameters = {type(node): current_parameters(node) for node in nodes}
        except (KeyboardInterrupt, ExternalShutdownException):
            if joined is not None:              # stopped while rejoining: no new graph
                joined[0].try_shutdown()
                joined = None
        finally:
            watchdog.stopping(grace)
            tear_down(nodes, executor, context)
            watchdog.cancel()
        if joined is None:
            return
        context, placeholder = joined
        name, text = reason
        REJOINS.setdefault(name, []).append(text)


class OwnParticipant:
    """
    A node on a context of its own (its own DDS participant), spun when asked: a tool's view.

    What the bring-up, the benchmarks and a CLI-like probe look at the graph with, beside
    whatever else the process runs; :meth:`close` leaves the graph.
    """

    def __init__(self, name, **node_options):
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context, **node_options)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, seconds):
        """Take what arrived, waiting up to ``seconds``."""
        self.executor.spin_once(timeout_sec=seconds)

    def close(self):
        """Release the executor and the node, then shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def rejoin_reason(nodes):
    """Return ``(node name, reason)`` of the first node asking to rejoin the graph, or None."""
    for node in nodes:
        watch = getattr(node, 'rejoin', None)
        if watch is not None and watch.requested is not None:
            return node.get_name(), watch.requested
    return None


def new_participant(args):
    """
    Return ``(context, placeholder node)``: a new context whose DDS participant already exists.

    Made while the old participant still holds its participant id, so Fast DDS gives the new
    one another (the lowest free one) and, with it, new shared-memory and UDP ports.
    """
    context = Context()
    rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    return context, rclpy.create_node(f'rejoining_{os.getpid()}', context=context,
                                      start_parameter_services=False)


def current_parameters(node):
    """Return ``node``'s parameters as they are now, as overrides for the node made anew."""
    return [node.get_parameter(name) for name in node.list_parameters([], 0).names]


def tear_down(nodes, executor, context):
    """
    Stop the nodes' threads, release ``executor``, destroy ``nodes``, shut ``context`` down.

    Threads first (a node's ``stop_threads``, where it has one), the first made first: a
    simulator stepping flat out holds the GIL, and beside it the rest of the teardown took
    seconds (docs/faults.md). The nodes are destroyed the last made first.
    """
    for node in nodes:
        if hasattr(node, 'stop_threads'):
            node.stop_threads()
    for node in nodes:
        executor.remove_node(node)
    executor.shutdown()
    # Released here, under the watchdog and while its nodes exist: an EventsExecutor left to the
    # frame's teardown releases its nodes' entities after rclpy's shutdown, and can hang there.
    del executor
    for node in reversed(nodes):
        node.destroy_node()
    context.try_shutdown()


def node_class(executable):
    """Return the node class of the package's node ``executable`` (its module's ``NAME``)."""
    try:
        module = importlib.import_module(f'hexapod_compliance.nodes.{executable}')
    except ModuleNotFoundError:
        raise ValueError(f'{executable!r} is not a node of hexapod_compliance') from None
    classes = [value for value in vars(module).values()
               if isinstance(value, type) and getattr(value, 'NAME', None) == executable]
    if len(classes) != 1:
        raise ValueError(f'{executable!r} is not a node of hexapod_compliance')
    return classes[0]


DDS_PROFILE = 'config/fastdds_profile.xml'
"""The node processes' Fast DDS profile: a participant announces itself every 0.5 s."""
DDS_PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'


def use_package_dds_profile(environment=os.environ):
    """
    Give this process's DDS participants :data:`DDS_PROFILE`, unless a profile is set already.

    Before ``rclpy.init``. A new participant (a ``ros2`` command-line call) that misses a busy
    process's first answer hears its next announcement within 0.5 s, not within Fast DDS's
    default 3 s. Other middlewares ignore the variable.
    """
    if not environment.get(DDS_PROFILE_VARIABLE):
        environment[DDS_PROFILE_VARIABLE] = str(resource_path(DDS_PROFILE))
    return environment


def run(node_class, args=None):
    """
    Parse ``--help`` (``node_class.PARAMETERS``), start rclpy, spin ``node_class()`` until stopped.

    A node may end its run by setting its ``finished`` attribute (a teleop's quit key); the
    shutdown has SHUTDOWN_GRACE_S, or the node class's own ``SHUTDOWN_GRACE_S``
    (:func:`run_until_signalled`).
    """
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(
        prog=node_class.NAME, description=sys.modules[node_class.__module__].__doc__,
        epilog=parameter_help(node_class.PARAMETERS),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.parse_args(remove_ros_args(argv)[1:])
    run_until_signalled([node_class], argv)


def run_until_signalled(node_classes, argv):
    """
    Start rclpy with ``argv``; spin ``node_classes``' nodes on one executor until stopped.

    The signals (SIGINT, SIGTERM) only set a flag: the spin loop then ends and
    :func:`spin_until_stopped` takes the nodes down, or a node sets its ``finished``. SIGUSR1
    prints every thread's Python stack to stderr (a process that hangs says where); the
    shutdown has the longest ``SHUTDOWN_GRACE_S`` of the classes (default SHUTDOWN_GRACE_S).
    """
    faulthandler.register(signal.SIGUSR1, all_threads=True)    # kill -USR1: where it hangs
    die_with_parent()
    use_package_dds_profile()
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set())
                for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    grace = max(getattr(c, 'SHUTDOWN_GRACE_S', SHUTDOWN_GRACE_S) for c in node_classes)
    try:
        spin_until_stopped(
            node_classes, lambda nodes: not stop.is_set() and
            not any(getattr(node, 'finished', False) for node in nodes), grace, args=argv)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
