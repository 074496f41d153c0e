# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The experiments of the rig paper (and the hexapod's flat walk) as data.

Each scenario names the parameter file its graph runs with (``config/<config>.yaml``, the same
file ``bringup`` uses) and what the experiment changes on top of it: the gait, the
disturbances, how long it runs and which leg it judges. Times are seconds from the moment the
boards are enabled and the robot leaves its stand.
"""

from dataclasses import dataclass, field
import math

from hexapod_compliance.resources import load_parameters

CONTROLLERS = ('open_loop', 'adaptive', 'fuzzy_adaptive')
"""The rig paper's three controllers, compared on every rig scenario."""
HEXAPOD_CONTROLLERS = ('open_loop', 'fuzzy_adaptive', 'active_compliance')
"""Compared on the hexapod: the rig paper's controller against the hexapod paper's."""
INSERTION_LAWS = ('normal_tangent', 'linear')
"""Compared on an insertion: eq. 6 against eq. 5 (the legs run their file's mode)."""
SPIKE_S = 0.05
"""Length of one sensor or command spike (five samples at 100 Hz)."""


@dataclass(frozen=True)
class Scenario:
    """
    One experiment.

    Attributes
    ----------
    name, figure, description : str
    config : str
        Parameter file stem under ``config/``.
    duration_s : float
        Simulated time of a full run.
    measured_leg : str
        The leg whose force is judged (the paper plots one leg).
    gait : dict
        ``gait_generator`` parameters replacing the file's.
    overrides : dict
        ``{node: {parameter: value}}`` replacing the file's (e.g. the funnel's offset).
    sensor_spikes : tuple of (leg, start, end, value)
        The leg's force reading is replaced by ``value`` (N) in ``[start, end)``.
    force_overrides : tuple of (leg, start, end, value)
        The leg's desired force is replaced by ``value`` (N) in ``[start, end)``: command
        spikes, or a load step.
    step_time : float or None
        A static run with a load step at this time is judged on the step.
    settle_s : float
        Body height and energy are judged after this time.
    controllers : tuple
        The controllers compared on it (on an insertion: the insertion laws).
    insertion_start_s : float or None
        An insertion scenario: the insertion starts at this time.

    """

    name: str
    config: str
    duration_s: float
    figure: str
    description: str
    measured_leg: str = 'rear'
    gait: dict = field(default_factory=dict)
    overrides: dict = field(default_factory=dict)
    sensor_spikes: tuple = ()
    force_overrides: tuple = ()
    settle_s: float = 4.0
    step_time: float = None
    controllers: tuple = CONTROLLERS
    insertion_start_s: float = None

    def parameters(self, node):
        """Return the ``ros__parameters`` of ``node`` for this scenario (file + overrides)."""
        try:
            values = load_parameters(f'config/{self.config}.yaml', node)
        except KeyError:
            values = {}
        try:
            values = {**load_parameters(f'config/{self.config}.yaml', '/**'), **values}
        except KeyError:
            pass
        if node == 'gait_generator':
            values.update(self.gait)
        values.update(self.overrides.get(node, {}))
        return values

    @property
    def robot(self):
        """Return ``rig`` or ``hexapod``."""
        return self.parameters('sim_hardware').get('robot', 'rig')


def _spikes(leg, *events):
    return tuple((leg, start, start + SPIKE_S, value) for start, value in events)


SCENARIOS = {s.name: s for s in (
    Scenario('rig_static_sand', 'rig_sand', 8.0, 'Fig. 7b',
             'Static support on sand: both feet stand on half the body weight each; at 3 s '
             'the load shifts to the rear foot (F_r 12 -> 18 N, the front 12 -> 6 N)',
             gait={'gait': 'stand', 'walking': False}, settle_s=3.0, step_time=3.0,
             force_overrides=(('rear', 3.0, math.inf, 18.0), ('front', 3.0, math.inf, 6.0))),
    Scenario('rig_sand', 'rig_sand', 16.0, 'Fig. 7c, 8a', 'Walking on sand, two gait cycles'),
    Scenario('rig_hard', 'rig_hard', 16.0, 'Fig. 8b', 'Walking on hard ground, two gait cycles'),
    Scenario('rig_soft', 'rig_soft', 16.0, '-', 'Walking on soft (foam-like) ground'),
    Scenario('rig_sand_sensor_disturbance', 'rig_sand', 10.0, 'Fig. 9a',
             'Walking on sand; the rear foot force reading jumps to 35 N at 5.8 s and 0 N at '
             '7.4 s', sensor_spikes=_spikes('rear', (5.8, 35.0), (7.4, 0.0))),
    Scenario('rig_sand_command_disturbance', 'rig_sand', 10.0, 'Fig. 9b',
             'Walking on sand; the rear foot desired force jumps to 35 N at 5.2 s and 0 N at '
             '7.2 s', force_overrides=_spikes('rear', (5.2, 35.0), (7.2, 0.0))),
    Scenario('rig_mixed', 'rig_mixed', 24.0, 'Fig. 10',
             'Walking across sand, hard and soft ground, three gait cycles', settle_s=2.0),
    Scenario('hexapod_flat', 'hexapod_flat', 12.0, '-',
             'The hexapod walking a tripod gait on hard flat ground', measured_leg='lm',
             settle_s=3.0, controllers=HEXAPOD_CONTROLLERS),
    Scenario('hexapod_soft', 'hexapod_soft', 18.0, 'hexapod paper, soft soil',
             'The hexapod walking a ripple gait (duty factor 0.75) on foam (400 N/m: a '
             'support foot sinks 4-5 cm)', measured_leg='lm', settle_s=3.0,
             controllers=HEXAPOD_CONTROLLERS),
    Scenario('hexapod_sand', 'hexapod_sand', 18.0, '-',
             'The hexapod walking a tripod gait on dry sand (plastic sinkage)',
             measured_leg='lm', settle_s=3.0, controllers=HEXAPOD_CONTROLLERS),
    Scenario('hexapod_obstacle', 'hexapod_obstacle', 16.0, 'hexapod paper, obstacle',
             'The hexapod walking into a 2 cm block across its path (x 0.30-0.40 m): each '
             'foot detects it and steps onto and over it', measured_leg='lm', settle_s=3.0,
             controllers=HEXAPOD_CONTROLLERS),
    Scenario('hexapod_mixed', 'hexapod_mixed', 30.0, '-',
             'The hexapod walking from hard ground onto foam (x 0.3 m) and sand (x 0.55 m)',
             measured_leg='lm', settle_s=3.0, controllers=HEXAPOD_CONTROLLERS),
    Scenario('insertion', 'insertion', 24.0, 'hexapod paper, Fig. 8',
             'The hexapod inserts the 60 mm tube on its front into a 65 mm hole behind a funnel '
             "110 mm deep whose axis is 40 mm to the left of and 15 mm above the tube's, moving "
             'its body only', measured_leg='lm', settle_s=1.0, controllers=INSERTION_LAWS,
             insertion_start_s=1.0),
)}


def scenario(name):
    """Return the scenario called ``name``; ValueError lists the known ones."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f'no scenario {name!r}; scenarios: {sorted(SCENARIOS)}') from None
