# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The desired foot forces: the body's weight, height and attitude terms, shared by the feet.

``F = W + k_h (h_ref - h) - d_h h'`` (within 0 and twice the weight), and on a free body (the
hexapod) the attitude moments ``M = -k_a (roll, pitch) - d_a (roll', pitch') - i_a int (roll,
pitch) dt`` (the integral within ``attitude_integral_limit``: it levels a body that soil of
uneven sinkage tilts), distributed among the stance legs by
:class:`~hexapod_compliance.control.force_distribution.ForceDistribution`: the least norm
weighted by each leg's load weight, inside friction cones, below the legs' force limit. A foot
that has just landed is asked for ``touchdown_force`` at least, so a force loop asked for
nothing does not lift it off again. On the rig (rails carry the moments) the weights alone share
the force. A measured load on the body (the tube's wrench) is taken over as well.

Sinkage (hexapod paper eq. 4): each stance foot's drop in world height since its touchdown is
fitted against its measured load
(:class:`~hexapod_compliance.control.active_compliance.SinkageEstimator`); a stance foot is
planned ``s_p = c_hat F_p`` lower (at most ``max_sinkage``), and a swing rises that much higher
than ``clearance``. No ROS here.
"""

from dataclasses import dataclass

from hexapod_compliance.control.active_compliance import SinkageEstimator
from hexapod_compliance.control.force_distribution import ForceDistribution, LEAST_WEIGHT
import numpy as np


@dataclass
class LegPlan:
    """What the gait asks of one leg this cycle."""

    reference: np.ndarray
    desired_force: float
    stance: bool
    load_weight: float
    searching: bool = False
    blocked: bool = False
    ground_force: np.ndarray = None
    """The distributed force on the foot (N, base_link axes); ``desired_force`` is its z."""


class LoadPlanner:
    """
    The feet's desired forces and the soil's sinkage under each (see module docstring).

    Parameters
    ----------
    geometry : BodyGeometry
    parameters : GaitParameters

    """

    def __init__(self, geometry, parameters):
        self.geometry = geometry
        self.sinkage = {name: SinkageEstimator() for name in geometry.leg_names}
        """Each leg's load-sinkage fit of the soil under it."""
        self.attitude_integral = np.zeros(3)
        self.support = None
        """The last :class:`~hexapod_compliance.control.force_distribution.Distribution`."""
        self.configure(parameters)

    def configure(self, parameters):
        """Take new gait parameters (validated)."""
        self.parameters = p = parameters
        self.distribution = ForceDistribution(p.friction_coefficient, p.max_leg_force_n,
                                              balance_moments=self.geometry.robot != 'rig')
        for estimator in self.sinkage.values():
            estimator.forgetting = p.sinkage_forgetting
            estimator.max_sinkage = p.max_sinkage_m

    def clearance(self, name):
        """Return how high (m) the leg swings: the clearance plus the sinkage under its load."""
        p = self.parameters
        share = p.body_weight_n * 2.0 / len(self.sinkage)   # a foot's load in a tripod or rig
        return p.clearance_m + self.sinkage[name].expected_sinkage(share)

    def learn_sinkage(self, legs, feet, normal_forces, contacts, height, to_level):
        """Fit each stance foot's world height drop since its touchdown against its load."""
        for name, leg in legs.items():
            estimator = self.sinkage[name]
            if not (leg.stance and contacts.get(name, False)) or name not in feet:
                if not leg.stance:
                    estimator.lift_off()
                continue
            foot_height = height + float((to_level @ np.asarray(feet[name], dtype=float))[2])
            if estimator.surface is None:
                estimator.touch_down(foot_height)
            else:
                estimator.update(foot_height, float(normal_forces.get(name, 0.0)))

    def plan(self, legs, weights, dt, inputs, to_level, target_height, time):
        """
        Return ``{leg: LegPlan}``: each foot's reference and distributed force.

        ``legs`` the :class:`~hexapod_compliance.locomotion.swing.LegState` of each leg,
        ``weights`` their load weights, ``inputs`` the cycle's
        :class:`~hexapod_compliance.locomotion.gait.GaitInputs`, ``to_level`` the rotation from
        base_link to the level frame, ``target_height`` (m) the body height to hold, ``time``
        the gait's (s).
        """
        p = self.parameters
        contacts = inputs.contacts
        total_force = p.body_weight_n + p.height_gain_n_per_m * (target_height - inputs.height) \
            - p.height_damping_n_s_per_m * inputs.height_rate
        total_force = min(2.0 * p.body_weight_n, max(0.0, total_force))
        roll, pitch, roll_rate, pitch_rate = (float(a) for a in inputs.attitude)
        if p.attitude_integral_nm_per_rad_s > 0.0 and any(
                leg.stance and contacts.get(name, False) for name, leg in legs.items()):
            bound = p.attitude_integral_limit_nm / p.attitude_integral_nm_per_rad_s
            self.attitude_integral = np.clip(
                self.attitude_integral + np.array([roll, pitch, 0.0]) * dt, -bound, bound)
        moment = -p.attitude_gain_nm_per_rad * np.array([roll, pitch, 0.0]) \
            - p.attitude_damping_nm_s_per_rad * np.array([roll_rate, pitch_rate, 0.0]) \
            - p.attitude_integral_nm_per_rad_s * self.attitude_integral
        contact_offset = np.array([0.0, 0.0, self.geometry.foot_radius])
        # Every stance foot in contact may help to balance (one ramping in or out at a high
        # price); a stance foot that has lost contact cannot push: it is asked for the
        # touchdown force only, and searches for the ground.
        supporting = {name: max(weights[name], LEAST_WEIGHT)
                      if leg.stance and contacts.get(name, False) else 0.0
                      for name, leg in legs.items()}
        floors = {name: p.touchdown_force_n for name, leg in legs.items()
                  if supporting[name] > 0.0 and time - leg.touchdown_time < p.load_ramp_s}
        force = np.array([0.0, 0.0, total_force])
        if inputs.external_wrench is not None:
            force = force - to_level @ np.asarray(inputs.external_wrench[0], dtype=float)
            moment = moment - to_level @ np.asarray(inputs.external_wrench[1], dtype=float)
        self.support = self.distribution.solve(
            {name: to_level @ (leg.reference - contact_offset) for name, leg in legs.items()},
            supporting, force, moment, floors)
        plans = {}
        for name, leg in legs.items():
            ground = self.support.forces.get(name, np.zeros(3))
            if leg.stance and supporting[name] == 0.0:
                ground = np.array([0.0, 0.0, p.touchdown_force_n])
            in_body = to_level.T @ ground
            reference = leg.reference.copy()
            if leg.stance:                     # eq. 4: lower the foot by the expected sinkage
                reference[2] -= self.sinkage[name].expected_sinkage(in_body[2])
            plans[name] = LegPlan(reference, float(in_body[2]), leg.stance,
                                  weights[name], leg.searching, leg.blocked, in_body)
        return plans
