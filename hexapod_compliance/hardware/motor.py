# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Geared DC motor of a leg joint (rig paper Table 3), numpy only.

Armature: ``V = R_a i + k_E' omega_m`` (inductance neglected), torque ``tau_m = k_M i``, gear
``omega_m = N_G omega``; at the joint ``tau = eta N_G (k_M i - B_eff omega_m)`` and the rotor
adds ``J_eff N_G^2`` of inertia. The board's position servo is a PD law on the joint angle
whose output voltage is clamped to the supply and whose current is clamped to the limit, so
the joint torque and speed can never exceed what the motor gives. The armature's electrical
power ``P = i (R_a i + k_E' omega_m)`` (only positive power is drawn from the supply)
integrates to the energy.
"""

from dataclasses import dataclass
import math

import numpy as np

RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class MotorParameters:
    """
    Table 3 in SI units.

    k_E = 563 rpm/V is a speed constant; its inverse is the back-EMF constant
    (1 / (563 rpm/V) = 0.01696 V s/rad, matching k_M = 17 mN m/A). B_eff is read as
    4.4 uN m/rpm (FIELD_NOTES: the printed mN m/rpm gives a motor that cannot turn).
    """

    armature_resistance: float = 9.72
    speed_constant_rpm_per_v: float = 563.0
    torque_constant: float = 0.017
    gear_ratio: float = 200.0
    efficiency: float = 0.7
    rotor_inertia: float = 2.19e-7
    rotor_damping: float = 4.4e-6 / RPM
    supply_voltage: float = 24.0
    current_limit: float = 2.0

    @property
    def back_emf_constant(self):
        """Back-EMF constant (V s/rad)."""
        return 1.0 / (self.speed_constant_rpm_per_v * RPM)

    @property
    def reflected_inertia(self):
        """Rotor inertia seen at the joint, ``J N^2`` (kg m^2)."""
        return self.rotor_inertia * self.gear_ratio ** 2

    @property
    def joint_torque_per_amp(self):
        """Joint torque per armature ampere, ``eta N_G k_M`` (N m/A), rotor friction aside."""
        return self.efficiency * self.gear_ratio * self.torque_constant

    def electrical_power(self, current, joint_velocity):
        """
        Return the power drawn from the supply (W, never negative).

        ``P = i (R_a i + k_E' N_G omega)``: the armature's voltage times its current; the
        drive's own losses are neglected and regenerated power is not returned to the supply.
        Works on scalars and numpy arrays.
        """
        voltage = self.armature_resistance * current + \
            self.back_emf_constant * self.gear_ratio * joint_velocity
        return np.maximum(0.0, voltage * current)

    @property
    def stall_torque(self):
        """Largest joint torque (N m): at the current limit or at stall on the supply."""
        current = min(self.current_limit, self.supply_voltage / self.armature_resistance)
        return self.efficiency * self.gear_ratio * self.torque_constant * current

    @property
    def no_load_speed(self):
        """Joint speed (rad/s) at which the back-EMF equals the supply voltage."""
        return self.supply_voltage / (self.back_emf_constant * self.gear_ratio)


def _symmetric_clip(value, limit):
    """Return ``value`` clipped to ``+-limit``: ``np.clip``'s result at a third of its cost."""
    return np.minimum(np.maximum(value, -limit), limit)


@dataclass
class MotorOutput:
    """One servo step's result: joint torque (N m), voltage (V), current (A), power (W)."""

    torque: np.ndarray
    voltage: np.ndarray
    current: np.ndarray
    power: np.ndarray


class JointServo:
    """
    The board's position servo law driving the motor model, for any number of joints at once.

    ``V = clip(k_p (q_ref - q) - k_d omega, +-V_supply)``, current from the armature equation,
    clipped to the current limit; returns the joint torque and the electrical quantities. An
    unpowered joint (bridge open) has ``V = i = 0``: only the rotor's damping acts.
    """

    def __init__(self, parameters=None, position_gain=800.0, velocity_gain=5.0):
        self.parameters = MotorParameters() if parameters is None else parameters
        self.position_gain = float(position_gain)
        self.velocity_gain = float(velocity_gain)

    def step(self, target, position, velocity, powered=True):
        """
        Return the :class:`MotorOutput` for joint ``position`` (rad), ``velocity`` (rad/s).

        Scalars or arrays (elementwise; ``powered`` may be a per-joint mask): one call for all
        joints of a robot costs about what one joint's costs.
        """
        p = self.parameters
        motor_speed = p.gear_ratio * velocity
        command = self.position_gain * (target - position) - self.velocity_gain * velocity
        voltage = np.where(powered, _symmetric_clip(command, p.supply_voltage), 0.0)
        current = np.where(powered, _symmetric_clip((voltage - p.back_emf_constant * motor_speed)
                                                    / p.armature_resistance,
                                                    p.current_limit), 0.0)
        torque = p.efficiency * p.gear_ratio * (
            p.torque_constant * current - p.rotor_damping * motor_speed)
        return MotorOutput(torque, voltage, current, p.electrical_power(current, velocity))
