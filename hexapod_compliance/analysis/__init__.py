# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""A run measured: time series of a trace, and the measures on them. No ROS here."""
