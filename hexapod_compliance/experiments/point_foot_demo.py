# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""The control core on one foot pressed into sand, hard and soft ground."""

from hexapod_compliance.control.force_tracking import ForceTrackingConfig, ForceTrackingController
from hexapod_compliance.experiments.metrics import force_tracking_metrics
from hexapod_compliance.resources import load_parameters
from hexapod_compliance.sim.point_foot import simulate_point_foot
from hexapod_compliance.sim.soil import ElasticSoil, PlasticSoil

SURFACE_DEPTH = 0.2
"""Ground surface below the leg mount: the rig's body height, m."""
DESIRED_FORCE = 12.0
"""The rig paper's desired foot force, N."""
GROUNDS = {
    'sand': PlasticSoil,
    'hard': lambda: ElasticSoil(1.0e5),
    'soft': lambda: ElasticSoil(3.0e3, damping=5.0),
}
CONTROLLERS = ('adaptive', 'fuzzy_adaptive')
"""Open loop needs the body's weight to load the foot; it is compared in the walking rig."""
RAMP_S = 1.0
"""
F_r rises from 0 to its value over this time, as the gait ramps it, s. On stiff ground the
impedance's damping adds about ``b_d / k_d * dF_r/dt`` (0.75 s times the ramp rate) meanwhile.
"""
APPROACH_SPEED = 0.005
"""Downward speed of the foot before touchdown, m/s."""


def run_point_foot_comparison(duration=6.0, rate_hz=100.0, noise_n=0.05, seed=1):
    """
    Touch down from 1 cm above each ground and hold F_r; return a list of result rows.

    Each row has ``ground``, ``controller`` and the force-tracking metrics, computed on the
    true foot force. F_r ramps up over :data:`RAMP_S` as the gait does.
    """
    parameters = load_parameters('config/force_tracking.yaml', 'impedance_controller')
    rows = []
    for ground, make_soil in GROUNDS.items():
        for controller_name in CONTROLLERS:
            config = ForceTrackingConfig.from_mapping({**parameters, 'mode': controller_name})
            controller = ForceTrackingController(config)
            run = simulate_point_foot(
                controller, make_soil(), SURFACE_DEPTH,
                lambda t: DESIRED_FORCE * min(1.0, t / RAMP_S), duration, rate_hz=rate_hz,
                start_depth=SURFACE_DEPTH, approach_speed=APPROACH_SPEED, noise_n=noise_n,
                seed=seed)
            metrics = force_tracking_metrics(run.time, run.force, DESIRED_FORCE)
            rows.append({'ground': ground, 'controller': controller_name, **metrics})
    return rows


def format_table(rows):
    """Format the comparison rows as a plain-text table."""
    header = f'{"ground":<6} {"controller":<15} {"rise [s]":>9} {"overshoot [%]":>14} ' \
             f'{"steady err [%]":>15} {"rms err [N]":>12}'
    lines = [header, '-' * len(header)]
    for row in rows:
        lines.append(f'{row["ground"]:<6} {row["controller"]:<15} {row["rise_time_s"]:>9.3f} '
                     f'{row["overshoot_pct"]:>14.2f} {row["steady_state_error_pct"]:>15.3f} '
                     f'{row["force_rms_error_n"]:>12.3f}')
    return '\n'.join(lines)
