# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""rosbag2 bags with rosbags: writing, salvaging, reading into traces, replay scheduling."""
