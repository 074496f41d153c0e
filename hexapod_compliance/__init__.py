# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Compliance control for a legged robot and its two-leg test rig (ROS 2 Jazzy)."""
