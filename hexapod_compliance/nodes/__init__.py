# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Thin rclpy node wrappers, one module per node: parameters, topics, calls into the core."""
