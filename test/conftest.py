# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Test settings shared by every test: loopback-only DDS, one ROS domain per run."""

import os
import random

# Before anything imports rclpy: keep DDS discovery on this machine and apart from parallel runs.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(1, 100)))
