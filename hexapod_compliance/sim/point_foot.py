# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
One foot pressed on a soil model along the normal: the smallest closed force loop.

The foot follows its position command through a first-order servo lag (or exactly, with
``servo_time_constant = 0``), the soil answers with a normal force, the force sensor adds noise,
and the force goes through the same Butterworth filter and contact detector as on the robot.
Used by ``make demo`` before the full simulation exists, by tests and by benchmarks.
"""

from dataclasses import dataclass
import math

from hexapod_compliance.sensing.contact import ContactDetector
from hexapod_compliance.sensing.filters import ButterworthLowpass
import numpy as np


@dataclass
class PointFootRun:
    """Time series of one run (arrays of equal length, SI units)."""

    time: np.ndarray
    force: np.ndarray
    filtered_force: np.ndarray
    desired_force: np.ndarray
    foot_depth: np.ndarray
    command_depth: np.ndarray
    contact: np.ndarray
    state: np.ndarray


def simulate_point_foot(controller, soil, surface_depth, desired_force, duration, rate_hz=100.0,
                        start_depth=None, approach_speed=0.02, servo_time_constant=0.0,
                        filter_cutoff_hz=20.0, filter_order=2, noise_n=0.0, seed=0):
    """
    Run ``controller`` (a ForceTrackingController) on ``soil`` for ``duration`` s.

    Parameters
    ----------
    controller : ForceTrackingController
        The controller under test; it is stepped once per control period.
    soil : ElasticSoil or PlasticSoil
        Ground model answering the foot's penetration with a normal force.
    surface_depth : float
        Depth of the undisturbed ground surface below the leg mount (m).
    desired_force : float or callable
        F_r (N), constant or a function of time.
    duration : float
        Simulated time (s).
    rate_hz : float
        Control, sensing and servo rate (Hz).
    start_depth : float, optional
        Initial foot depth (m); defaults to the surface (foot just touching).
    approach_speed : float
        Downward speed (m/s) of the reference while the foot has not touched down.
    servo_time_constant : float
        Time constant (s) of the joint servo, seen as a lag on the foot depth.
    filter_cutoff_hz, filter_order : float, int
        The force sensor's Butterworth low-pass.
    noise_n : float
        Standard deviation (N) of white noise on the raw force reading.
    seed : int
        Seed of the noise generator.

    """
    dt = 1.0 / rate_hz
    steps = int(round(duration * rate_hz))
    depth = surface_depth if start_depth is None else float(start_depth)
    reference = depth
    sensor = ButterworthLowpass(filter_order, filter_cutoff_hz, rate_hz, channels=1)
    detector = ContactDetector()
    rng = np.random.default_rng(seed)
    servo_blend = 1.0 if servo_time_constant <= 0.0 else -math.expm1(-dt / servo_time_constant)
    target_of = desired_force if callable(desired_force) else (lambda _t: desired_force)
    normal_rate = 0.0
    raw = soil.reaction(depth - surface_depth, 0.0)
    sensor.reset(at_rest_on=[raw])
    names = ('time', 'force', 'filtered_force', 'desired_force', 'foot_depth', 'command_depth',
             'contact')
    columns = {key: np.zeros(steps) for key in names}
    states = np.zeros((steps, 5))
    for k in range(steps):
        t = k * dt
        raw = soil.reaction(depth - surface_depth, normal_rate)
        reading = raw + (noise_n * rng.standard_normal() if noise_n > 0.0 else 0.0)
        filtered = float(sensor.step([reading])[0])
        in_contact = detector.update(filtered)
        if not in_contact:
            reference += approach_speed * dt
        target = float(target_of(t))
        command = controller.update(dt, [0.0, 0.0, filtered], in_contact, [0.0, 0.0, -depth],
                                    [0.0, 0.0, -reference], target)
        command_depth = -float(command[2])
        new_depth = depth + servo_blend * (command_depth - depth)
        normal_rate = (new_depth - depth) / dt
        for key, value in (('time', t), ('force', raw), ('filtered_force', filtered),
                           ('desired_force', target), ('foot_depth', depth),
                           ('command_depth', command_depth), ('contact', in_contact)):
            columns[key][k] = value
        states[k] = controller.state()
        depth = new_depth
    return PointFootRun(state=states, **columns)
