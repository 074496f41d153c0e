# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Scenarios, metrics, reports and benchmarks."""
