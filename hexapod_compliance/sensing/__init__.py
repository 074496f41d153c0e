# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""ROS-free force sensing: streaming Butterworth filter, contact detector, sample guard."""
