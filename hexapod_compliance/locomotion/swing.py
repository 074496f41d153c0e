# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
A leg's swing: lift-off, the foot's path, touchdown, and what stops it on the way.

A swing runs from the lift-off point to a landing point half a stance's travel ahead of the
neutral stance (``V duty cycle / 2``, with the walked velocity ``V``): forward along a raised
cosine (which starts after the first and ends before the last ``swing_lift_fraction`` of the
swing, so that over rough ground the foot rises before it moves on and comes down from above;
the landing point is fixed when the transfer ends, and the foot comes straight down, not after
a landing point that a gait slowing at its support margin moves by centimetres a cycle), up
and down by ``clearance sin^2(pi s)``, so the foot lifts off and lands with zero velocity (no
impact on hard ground) on the ground where the measured body height puts it (within
``search_depth`` of the neutral stance). The swing ends at contact once past its top, or, when
the ground is lower, the foot keeps searching downward (up to ``search_depth``) until it finds
contact; a force in the transfer direction above ``obstacle_force`` stops the foot's forward
motion, backs it off and lifts it at ``obstacle_lift_speed`` until the force is gone; the rest
of the swing keeps that detour, so the foot passes over the obstacle and lands on or beyond it.
A foot that meets a face while searching for the ground climbs it (up and a little forward
while the force lasts, down again when it is gone) and lands on top. No ROS here.
"""

import math

import numpy as np


class LegState:
    """One leg's place in the gait: its references, stance or swing, and the swing's progress."""

    def __init__(self, neutral, offset):
        self.neutral = neutral
        self.offset = offset
        self.reference = neutral.copy()
        self.stance = True
        self.swing_start = neutral.copy()
        self.swing_progress = 0.0
        self.swing_time = None
        self.lift_at = None
        self.pending_swing_s = None
        self.detour = np.zeros(3)
        self.searching = False
        self.blocked = False
        self.touchdown_time = -math.inf
        self.landing = None                  # (x, y) fixed when the swing's transfer ends

    def lift_off(self, swing_time):
        """Begin a swing of ``swing_time`` (s) from where the reference is."""
        self.lift_at = None
        self.detour = np.zeros(3)
        self.stance = False
        self.swing_start = self.reference.copy()
        self.swing_progress = 0.0
        self.swing_time = swing_time
        self.searching = False
        self.landing = None

    def touch_down(self, foot, time):
        """
        Begin the stance at ``time`` where the foot is: the measured ``foot``'s horizontal place.

        The foot may have landed short of its swing reference: early on raised ground, or
        behind a landing point that a velocity step moved at once by ``dV duty cycle / 2``. A
        stance reference left there would drag the foot to it over the ground, and the body
        back by as much. The height stays the reference's (the force loop sets it). Without a
        measured foot, the swing reference.
        """
        if foot is not None and np.all(np.isfinite(foot)):
            self.reference[:2] = np.asarray(foot, dtype=float)[:2]
        self.stance = True
        self.searching = False
        self.touchdown_time = time

    def swing(self, parameters, progress_step, velocity, in_contact, transfer_force, dt,
              ground, clearance, foot, time):
        """
        Advance the swing by ``progress_step`` (of 1) over ``dt`` (s); touch down if it ends.

        ``velocity`` is the walked body velocity (m/s, base_link); ``ground`` the foot height
        (m, base_link) where the measured body height puts the ground; ``clearance`` (m) the
        swing's height; ``transfer_force`` (N) the force along the body's x on the foot;
        ``foot`` its measured position (or None); ``time`` the gait's (s).
        """
        p = parameters
        landing = self.neutral + velocity * (p.duty_factor * p.cycle_s / 2.0)
        if self.landing is not None:              # the transfer is over: straight down
            landing[:2] = self.landing
        landing[2] = min(self.neutral[2] + p.search_depth_m,
                         max(self.neutral[2] - p.search_depth_m, ground))
        self.blocked = abs(transfer_force) > p.obstacle_force_n
        if self.searching:
            if in_contact or self.reference[2] <= self.neutral[2] - p.search_depth_m:
                self.touch_down(foot, time)
            else:
                # Down to the ground; up and on over an obstacle's face it lands against.
                step = np.array([0.25, 0.0, 1.0]) * (p.obstacle_lift_speed_mps * dt) \
                    if self.blocked else np.array([0.0, 0.0, -p.search_speed_mps * dt])
                self.reference = self.reference + step
            return
        if in_contact and self.swing_progress > 0.5:
            self.touch_down(foot, time)
            return
        if self.blocked:
            # Stopped by an obstacle: back off a little and rise over it; the swing goes on
            # from there at this height (the offsets stay until the foot lands).
            self.detour += np.array([-0.25, 0.0, 1.0]) * (p.obstacle_lift_speed_mps * dt)
        else:
            self.swing_progress = min(1.0, self.swing_progress + progress_step)
        s = self.swing_progress
        lift = p.swing_lift_fraction                # the foot rises before it moves on
        transfer = min(1.0, max(0.0, (s - lift) / (1.0 - 2.0 * lift)))
        if transfer >= 1.0 and self.landing is None:
            self.landing = landing[:2].copy()
        blend = 0.5 - 0.5 * math.cos(math.pi * transfer)
        reference = self.swing_start + blend * (landing - self.swing_start) + self.detour
        reference[2] += clearance * math.sin(math.pi * s) ** 2
        self.reference = reference
        if self.blocked:
            return
        if s >= 1.0:
            if in_contact:
                self.touch_down(foot, time)
            else:
                self.searching = True
