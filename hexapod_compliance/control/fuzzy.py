# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Mamdani fuzzy tuner of the adaptation gain xi (rig paper eq. 7-8, Table 2).

Inputs, normalised by their gains and clipped to [-1, 1]::

    devF = (F_r - F) |sign F|        (zero out of contact),    dev_n = clip(devF / gamma_devF)
    incF = F(k) - F(k-1),                                      inc_n = clip(incF / gamma_incF)

Seven Gaussian sets NB..PB centred at -1, -2/3, ..., 1 with sigma = 0.1416 on inputs and output;
rule strength ``w = min(mu_inc, mu_dev)``, min implication, max aggregation, centre of gravity
(piecewise-linear, as scikit-fuzzy computes it) on a sampled output universe. The output is
``delta_xi = gamma_dxi * u``; :class:`XiSchedule` turns it into xi, either absolutely
(``xi = xi0 + delta_xi``) or incrementally (``xi(k) = xi(k-1) + delta_xi``), clamped.
"""

import math

import numpy as np

LABELS = ('NB', 'NM', 'NS', 'ZO', 'PS', 'PM', 'PB')
CENTRES = np.linspace(-1.0, 1.0, 7)
SIGMA = 0.1416
"""Width of the Gaussian sets: neighbours cross at 0.5 (MATLAB's default for seven sets)."""

RULES = (
    # Rows incF NB..PB, columns devF NB..PB: the consequent label of each rule.
    ('NB', 'NB', 'NB', 'NB', 'NS', 'NS', 'ZO'),
    ('NM', 'NM', 'NM', 'NM', 'ZO', 'ZO', 'ZO'),
    ('NM', 'NM', 'NS', 'NS', 'ZO', 'ZO', 'NS'),
    ('NB', 'NM', 'NS', 'ZO', 'PS', 'PM', 'PB'),
    ('PS', 'ZO', 'ZO', 'PS', 'PS', 'PM', 'PM'),
    ('ZO', 'ZO', 'ZO', 'PM', 'PM', 'PM', 'PM'),
    ('ZO', 'PS', 'PS', 'PB', 'PB', 'PB', 'PB'),
)
"""Table 2 of the rig paper."""

GAMMA_DEV_F = 50.0
"""Normalising gain of the force deviation, N."""
GAMMA_INC_F = 0.4
"""Normalising gain of the force increment, N per control cycle."""
GAMMA_DELTA_XI = 5.0
"""Output gain: delta_xi = GAMMA_DELTA_XI * u."""

XI_UPDATE_FORMS = ('absolute', 'incremental')


def gaussian(x, centre, sigma=SIGMA):
    """Gaussian membership ``exp(-(x - c)^2 / (2 sigma^2))``."""
    return np.exp(-0.5 * ((np.asarray(x, dtype=float) - centre) / sigma) ** 2)


def centroid(universe, membership):
    """
    Centre of gravity of a piecewise-linear membership function over a sampled universe.

    Exact for linear pieces: ``sum(int x mu dx) / sum(int mu dx)`` segment by segment.
    """
    x1, x2 = universe[:-1], universe[1:]
    y1, y2 = membership[..., :-1], membership[..., 1:]
    width = x2 - x1
    area = 0.5 * width * (y1 + y2)
    moment = width * (x1 * (y1 + y2) / 2.0 + width * (y1 / 6.0 + y2 / 3.0))
    total = area.sum(axis=-1)
    return moment.sum(axis=-1) / np.maximum(total, np.finfo(float).eps)


_SURFACES = {}
"""Precomputed surfaces by (output resolution, surface resolution), shared by all tuners."""
INFER_BLOCK = 512
"""Points inferred together: their aggregated sets (0.8 MB) stay in the cache. The whole
surface at once gives the same values in 0.6-1.1 s of a fresh process's CPU, against 0.2 s."""


class FuzzyTuner:
    """
    The 7x7 Mamdani tuner: exact inference, a precomputed surface and the physical face.

    Parameters
    ----------
    gamma_dev_f, gamma_inc_f, gamma_delta_xi : float
        Normalising gains (N, N per cycle, dimensionless).
    output_resolution : int
        Samples of the output universe [-1, 1] for the centre of gravity.
    surface_resolution : int
        Grid points per axis of the precomputed surface (bilinear interpolation).

    """

    def __init__(self, gamma_dev_f=GAMMA_DEV_F, gamma_inc_f=GAMMA_INC_F,
                 gamma_delta_xi=GAMMA_DELTA_XI, output_resolution=201, surface_resolution=161):
        self.set_gains(gamma_dev_f, gamma_inc_f, gamma_delta_xi)
        self.universe = np.linspace(-1.0, 1.0, int(output_resolution))
        self._output_sets = gaussian(self.universe[None, :], CENTRES[:, None])
        index = {label: i for i, label in enumerate(LABELS)}
        consequents = np.array([[index[label] for label in row] for row in RULES])
        self._rules_of_output = [consequents == out for out in range(len(LABELS))]
        self._grid = np.linspace(-1.0, 1.0, int(surface_resolution))
        self._step = self._grid[1] - self._grid[0]
        self._last = len(self._grid) - 1
        key = (len(self.universe), len(self._grid))
        table = _SURFACES.get(key)
        if table is None:                 # the surface depends only on the resolutions
            dev, inc = np.meshgrid(self._grid, self._grid)
            table = self._infer_many(dev.ravel(), inc.ravel()).reshape(dev.shape)
            table.setflags(write=False)
            _SURFACES[key] = table
        self._table = table.tolist()
        self.surface_table = table
        """Precomputed surface: ``surface_table[i, j]`` = infer(dev=grid[j], inc=grid[i])."""

    def set_gains(self, gamma_dev_f, gamma_inc_f, gamma_delta_xi):
        """Set the normalising gains; each must be positive and finite."""
        for name, value in (('gamma_dev_f', gamma_dev_f), ('gamma_inc_f', gamma_inc_f),
                            ('gamma_delta_xi', gamma_delta_xi)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be positive and finite, got {value}')
        self.gamma_dev_f = float(gamma_dev_f)
        self.gamma_inc_f = float(gamma_inc_f)
        self.gamma_delta_xi = float(gamma_delta_xi)

    @property
    def grid(self):
        """Grid (per axis) of the precomputed surface."""
        return self._grid

    def _infer_many(self, dev_n, inc_n):
        dev_n = np.clip(np.asarray(dev_n, dtype=float).reshape(-1), -1.0, 1.0)
        inc_n = np.clip(np.asarray(inc_n, dtype=float).reshape(-1), -1.0, 1.0)
        return np.concatenate([np.empty(0)] + [
            self._infer_block(dev_n[k:k + INFER_BLOCK], inc_n[k:k + INFER_BLOCK])
            for k in range(0, len(dev_n), INFER_BLOCK)])

    def _infer_block(self, dev_n, inc_n):
        """Return the Mamdani outputs of clipped, flat inputs: min implication, max, COG."""
        mu_dev = gaussian(dev_n[:, None], CENTRES[None, :])
        mu_inc = gaussian(inc_n[:, None], CENTRES[None, :])
        strength = np.minimum(mu_inc[:, :, None], mu_dev[:, None, :])
        aggregated = np.zeros((len(dev_n), len(self.universe)))
        for out, mask in enumerate(self._rules_of_output):
            level = strength[:, mask].max(axis=1)
            np.maximum(aggregated, np.minimum(level[:, None], self._output_sets[out]),
                       out=aggregated)
        return centroid(self.universe, aggregated)

    def infer(self, dev_n, inc_n):
        """Exact Mamdani output u in [-1, 1] for normalised inputs (scalars or arrays)."""
        result = self._infer_many(dev_n, inc_n)
        return float(result[0]) if np.ndim(dev_n) == 0 and np.ndim(inc_n) == 0 else \
            result.reshape(np.broadcast(np.asarray(dev_n), np.asarray(inc_n)).shape)

    def surface(self, dev_n, inc_n):
        """
        Precomputed surface, bilinear between grid points: the hot-path form of :meth:`infer`.

        Scalar inputs (floats), clipped to [-1, 1]. Within 0.5 % of the output range of the
        exact inference everywhere (tested).
        """
        x = (min(1.0, max(-1.0, dev_n)) + 1.0) / self._step
        y = (min(1.0, max(-1.0, inc_n)) + 1.0) / self._step
        j = min(int(x), self._last - 1)
        i = min(int(y), self._last - 1)
        tx, ty = x - j, y - i
        row0, row1 = self._table[i], self._table[i + 1]
        bottom = row0[j] + tx * (row0[j + 1] - row0[j])
        top = row1[j] + tx * (row1[j + 1] - row1[j])
        return bottom + ty * (top - bottom)

    def normalise(self, dev_f, inc_f):
        """Normalised inputs ``(clip(devF / gamma_devF), clip(incF / gamma_incF))``."""
        return (min(1.0, max(-1.0, dev_f / self.gamma_dev_f)),
                min(1.0, max(-1.0, inc_f / self.gamma_inc_f)))

    def delta_xi(self, dev_f, inc_f):
        """Change of xi for a force deviation ``dev_f`` (N) and increment ``inc_f`` (N/cycle)."""
        dev_n, inc_n = self.normalise(dev_f, inc_f)
        return self.gamma_delta_xi * self.surface(dev_n, inc_n)


def force_deviation(desired_force, force, in_contact):
    """
    ``devF = (F_r - F) |sign F|``: the force error, zero when the foot is out of contact.

    The contact flag stands for ``|sign F|``: a filtered force is never exactly zero in the air.
    """
    return desired_force - force if in_contact else 0.0


class XiSchedule:
    """
    xi from the tuner's delta_xi, clamped to ``[xi_min, xi_max]``.

    ``absolute``: ``xi(k) = xi0 + delta_xi(k)``;
    ``incremental``: ``xi(k) = xi(k-1) + delta_xi(k)``.
    """

    def __init__(self, xi0, xi_min, xi_max, form='incremental'):
        self.configure(xi0, xi_min, xi_max, form)
        self.xi = self.xi0

    def configure(self, xi0, xi_min, xi_max, form):
        """Set the schedule; the current xi is kept (clamped into the new range)."""
        if form not in XI_UPDATE_FORMS:
            raise ValueError(f'xi update form must be one of {XI_UPDATE_FORMS}, got {form!r}')
        if not (math.isfinite(xi_min) and math.isfinite(xi_max) and 0.0 < xi_min <= xi_max):
            raise ValueError(f'need 0 < xi_min <= xi_max, got [{xi_min}, {xi_max}]')
        if not xi_min <= xi0 <= xi_max:
            raise ValueError(f'xi0 = {xi0} lies outside [{xi_min}, {xi_max}]')
        self.xi0, self.xi_min, self.xi_max = float(xi0), float(xi_min), float(xi_max)
        self.form = form
        if hasattr(self, 'xi'):
            self.xi = min(self.xi_max, max(self.xi_min, self.xi))

    def reset(self):
        """Back to xi0."""
        self.xi = self.xi0

    def update(self, delta_xi):
        """Apply one tuner output and return the clamped xi."""
        base = self.xi if self.form == 'incremental' else self.xi0
        self.xi = min(self.xi_max, max(self.xi_min, base + delta_xi))
        return self.xi
