# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""ROS-free hardware layer: CAN protocol, bus factory, motor model, driver logic."""
