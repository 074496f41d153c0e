# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The ``main()`` of every node: ``--help`` lists the parameters, then spin until stopped."""

import argparse
import ctypes
import faulthandler
import os
import signal
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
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


def run(node_class, specs, args=None):
    """
    Parse ``--help``, start rclpy, spin ``node_class()`` until SIGINT, SIGTERM or ``finished``.

    A node may end its run by setting its ``finished`` attribute (a teleop's quit key).

    The signals only set a flag: the spin loop then ends, the node is destroyed (its threads
    stopped) and only then is rclpy shut down, so nothing runs on a context being torn down.
    SIGUSR1 prints every thread's Python stack to stderr (a node that hangs says where); a
    shutdown that takes over SHUTDOWN_GRACE_S prints them and exits with status 1 by itself.
    """
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(
        prog=node_class.NAME, description=sys.modules[node_class.__module__].__doc__,
        epilog=parameter_help(specs), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.parse_args(remove_ros_args(argv)[1:])
    faulthandler.register(signal.SIGUSR1, all_threads=True)    # kill -USR1: where it hangs
    die_with_parent()
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set())
                for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = node_class()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok() and not getattr(node, 'finished', False):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        faulthandler.dump_traceback_later(SHUTDOWN_GRACE_S, exit=True)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
