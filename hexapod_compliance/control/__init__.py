# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""ROS-free control core: impedance, adaptive estimator, fuzzy tuner, force tracking."""
