# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Test settings shared by every test: loopback-only DDS, one ROS domain per run, fixtures."""

import os
import random

from hexapod_compliance.dds_environment import keep_dds_local
from hypothesis import settings
import pytest

# Before anything imports rclpy: keep DDS discovery on this machine and apart from parallel runs.
keep_dds_local()
os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(1, 100)))

# No time limit per example: on a shared, noisy machine an example's time says nothing of the
# code (a speed claim is a benchmark, not a test).
settings.register_profile('untimed', deadline=None)
settings.load_profile('untimed')


def fresh_ros_domain():
    """
    Move this test process (and the processes it starts) to a ROS domain of its own.

    Call before ``rclpy.init()``: tests that start node processes then cannot see nodes that
    earlier tests left behind while they shut down.
    """
    current = int(os.environ['ROS_DOMAIN_ID'])
    os.environ['ROS_DOMAIN_ID'] = str(1 + (current + random.randint(0, 98)) % 100)   # 1..100


@pytest.fixture
def slow_reports(monkeypatch):
    """Periodic /diagnostics once a minute: what a test then sees was reported at once."""
    from hexapod_compliance.nodes import messages       # after the environment is set
    monkeypatch.setattr(messages, 'DIAGNOSTICS_PERIOD_S', 60.0)


@pytest.fixture(scope='module')
def ros_in_a_domain_of_its_own():
    """Initialise rclpy for a test module in a ROS domain of its own; shut it down after."""
    fresh_ros_domain()
    import rclpy
    rclpy.init()
    yield
    rclpy.try_shutdown()
