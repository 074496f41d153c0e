# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Foot contact detection from the filtered normal force, with hysteresis."""

import math

CONTACT_THRESHOLD_N = 0.5
"""Filtered normal force above which a foot is in contact (DESIGN section 4), N."""


class ContactDetector:
    """
    Contact above ``threshold``; released only below ``threshold - hysteresis``.

    Parameters
    ----------
    threshold : float
        Force (N) above which contact is declared.
    hysteresis : float
        Band (N) below the threshold that the force must fall through before contact is released,
        so that noise around the threshold does not chatter.

    """

    def __init__(self, threshold=CONTACT_THRESHOLD_N, hysteresis=0.2):
        self.configure(threshold, hysteresis)
        self.in_contact = False

    def configure(self, threshold, hysteresis):
        """Set the threshold and hysteresis (N); the contact state is kept."""
        if not (math.isfinite(threshold) and threshold > 0.0):
            raise ValueError(f'contact threshold must be a positive force, got {threshold}')
        if not (math.isfinite(hysteresis) and 0.0 <= hysteresis < threshold):
            raise ValueError(
                f'hysteresis must lie in [0, threshold={threshold}) N, got {hysteresis}')
        self.threshold = float(threshold)
        self.hysteresis = float(hysteresis)

    def reset(self, in_contact=False):
        """Forget the history."""
        self.in_contact = bool(in_contact)

    def update(self, normal_force):
        """
        Update with one filtered normal force sample (N) and return the contact state.

        A non-finite sample leaves the state unchanged.
        """
        if math.isfinite(normal_force):
            if self.in_contact:
                self.in_contact = normal_force >= self.threshold - self.hysteresis
            else:
                self.in_contact = normal_force > self.threshold
        return self.in_contact
