# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The frames' small-vector arithmetic against numpy's own."""

from hexapod_compliance.frames import cross
from hypothesis import given, strategies as st
import numpy as np

VECTORS = st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=3, max_size=3)


@given(a=VECTORS, b=VECTORS)
def test_the_cross_product_is_numpys_bit_for_bit(a, b):
    expected = np.cross(np.array(a), np.array(b))
    assert cross(a, b).tobytes() == expected.tobytes()
    assert cross(np.array(a), np.array(b)).tobytes() == expected.tobytes()
