# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
The time series an experiment is judged on, whether it comes from a lockstep run or a bag.

Everything in it is what the node graph publishes (DESIGN section 3), so a recording of the
real robot gives the same :class:`Trace` as a simulation: per leg the filtered and raw normal
force (``/feet/force/filtered``, ``/feet/force/raw``), the desired force
(``/feet/reference``), stance and contact flags and the estimator state
(``/impedance/state``); the body pose (``/body/odom``); the joints (``/joint_states``:
position, velocity, effort). Built by appending samples, read as numpy arrays.
"""

from dataclasses import dataclass, field
import math

import numpy as np

LEG_CHANNELS = ('force', 'raw_force', 'desired_force', 'stance', 'contact', 'k_e_hat',
                'x_e_hat', 'xi', 'transfer_force')
"""
Per-leg series: N, N, N, 0/1, 0/1, N/m, m, 1, N (NaN where a source was not recorded);
``transfer_force`` is the filtered force along the body's x (what an obstacle pushes back).
"""

TOOL_CHANNELS = ('fx', 'fy', 'fz', 'normal_force', 'contact', 'phase')
"""
Insertion series: the tool force (N, tool frame: ``/tool/wrench``), the contact force F_n (N:
|f| in contact, 0 out of it; with friction 0.2 within 2 % of the normal force), contact (0/1)
and the insertion phase (:attr:`~hexapod_compliance.control.insertion.Phase.index`).
"""


class Series:
    """Samples of named channels at increasing times; appended as lists, read as arrays."""

    def __init__(self, channels):
        self.channels = tuple(channels)
        self._time, self._rows = [], []
        self._arrays = None

    def append(self, time, values):
        """Add one sample: ``values`` in the order of :attr:`channels`."""
        self._time.append(float(time))
        self._rows.append(values)
        self._arrays = None

    def __len__(self):
        return len(self._time)

    def _build(self):
        if self._arrays is None:
            rows = np.array(self._rows, dtype=float) if self._rows else \
                np.zeros((0, len(self.channels)))
            self._arrays = {'time': np.array(self._time, dtype=float)}
            for index, name in enumerate(self.channels):
                self._arrays[name] = rows[:, index] if rows.ndim == 2 else rows
        return self._arrays

    def __getitem__(self, name):
        return self._build()[name]

    def window(self, start=-math.inf, end=math.inf):
        """Return a boolean mask of the samples with ``start <= time < end``."""
        time = self['time']
        return (time >= start) & (time < end)


@dataclass
class Trace:
    """
    One run of the robot.

    ``legs`` maps a leg to its :class:`Series` of :data:`LEG_CHANNELS`; ``body`` has
    ``x y z roll pitch yaw`` (m, rad, world); ``joints`` has, for each joint name in
    ``joint_names``, ``<name>.position``, ``<name>.velocity``, ``<name>.effort``; ``tool`` the
    insertion's :data:`TOOL_CHANNELS` (empty when there was none).
    """

    robot: str
    joint_names: tuple
    legs: dict = field(default_factory=dict)
    body: Series = field(default_factory=lambda: Series(('x', 'y', 'z', 'roll', 'pitch',
                                                         'yaw')))
    joints: Series = None
    tool: Series = field(default_factory=lambda: Series(TOOL_CHANNELS))
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.joints is None:
            self.joints = Series([f'{name}.{kind}' for name in self.joint_names
                                  for kind in ('position', 'velocity', 'effort')])

    def leg(self, name):
        """Return the leg's series, created on first use."""
        if name not in self.legs:
            self.legs[name] = Series(LEG_CHANNELS)
        return self.legs[name]

    def joint_array(self, kind):
        """Return ``(time, values)`` with values of shape (samples, joints) for ``kind``."""
        values = np.column_stack([self.joints[f'{name}.{kind}'] for name in self.joint_names]) \
            if len(self.joints) else np.zeros((0, len(self.joint_names)))
        return self.joints['time'], values
