# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Simulation: soil models, the point-foot loop, and the PyBullet stand-in."""
