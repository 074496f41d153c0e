# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Force distribution among the support legs: least-norm foot forces that balance the body.

The support feet stand at ``r_i`` (m, from the centre of mass, gravity-aligned axes, z up), each
with a load weight ``w_i`` in (0, 1] (the gait's load ramps). The foot forces ``f_i`` (N, the
ground's push on each foot) solve::

    minimise    sum_i |f_i|^2 / w_i
    subject to  sum_i f_i = F,   sum_i r_i x f_i = M         (the wrench the body needs)
                f_i in its friction cone,  f_min_i <= f_i,z <= f_max

With no moment to balance and no bound active, ``f_i = F w_i / sum w``: the load shared by the
weights. Each force is written ``f_i = f_min_i z + sum_k lambda_ik e_k`` over the four edges
``e_k = (+-mu, 0, 1), (0, +-mu, 1)`` of the pyramid inscribed in the cone, with ``0 <=
lambda_ik <= (f_max - f_min_i) / 4``. Every such force lies in the cone
(``|f_x| + |f_y| <= mu (f_z - f_min_i)``) and below ``f_max`` (a vertical one reaches it): a
conservative inner set (a leg's least force adds no friction), in which the problem becomes a
bounded least-squares one (scipy's BVLS) with the balance as a heavily weighted penalty.
Its unbounded minimiser has a closed form, ``f = W A^T (A W A^T + I / B^2)^-1 (F, M)`` (``A``
the balance rows, ``B`` their weight, ``W`` the weights): when that answer balances the wrench
and lies in the inner set, as it does in steady walking, it is the bounded one too and BVLS is
not called.
When the wrench can be balanced the residual is negligible; when it cannot (too few legs, the
centre of mass outside the support polygon, a force limit) the answer is the nearest balance
the cones allow, with ``balanced`` False and the unbalanced wrench in ``residual``: never a
force outside a cone or above the limit.

The legs' controllers track the normal force only, so on flat ground (gravity along the
normal, no horizontal acceleration asked for) the tangential forces come out zero.
"""

from dataclasses import dataclass
import math

import numpy as np
from scipy.optimize import lsq_linear

BALANCE_WEIGHT = 1.0e5
"""Weight of the balance rows against the force norm rows (both in N)."""
MOMENT_LENGTH = 0.1
"""Moments are balanced in units of N x this length (m), comparable with forces."""
LEAST_WEIGHT = 1.0e-3
"""Weights below this (but positive) count as this: a leg just landing carries a little."""


@dataclass(frozen=True)
class Distribution:
    """
    The forces of one solve.

    Attributes
    ----------
    forces : dict
        ``{leg: f}`` the desired ground force on each support foot (N, the solve's axes).
    residual : numpy.ndarray
        Desired minus achieved ``(F, M)`` (N, N m).
    balanced : bool
        The wrench is balanced to ``tolerance``.
    margin_m : float
        Distance from the centre of mass's projection to the support polygon's nearest edge
        (m; negative outside, or with fewer than three feet).

    """

    forces: dict
    residual: np.ndarray
    balanced: bool
    margin_m: float


def support_margin(points):
    """
    Return the signed distance (m) from the origin to the edge of the points' convex hull (xy).

    Positive inside, negative outside; with fewer than three non-collinear points the hull has
    no inside and the distance is that to the hull (a segment or a point), negated.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) == 0:
        return -math.inf
    hull = _convex_hull(points)
    if len(hull) < 3:
        return -min(_distance_to_segment(hull[i], hull[(i + 1) % len(hull)])
                    for i in range(len(hull)))
    margins = []
    for i in range(len(hull)):
        a, b = hull[i], hull[(i + 1) % len(hull)]
        edge = b - a
        # Counter-clockwise hull: the inside is to the left of each edge.
        margins.append(float(edge[0] * (-a[1]) - edge[1] * (-a[0])) / np.linalg.norm(edge))
    inside = min(margins)
    if inside >= 0.0:
        return inside
    return -min(_distance_to_segment(hull[i], hull[(i + 1) % len(hull)])
                for i in range(len(hull)))


def _convex_hull(points):
    """Monotone chain: the hull's vertices counter-clockwise (collinear points dropped)."""
    unique = sorted({(float(x), float(y)) for x, y in points})
    if len(unique) < 3:
        return [np.array(p) for p in unique]

    def half(sequence):
        chain = []
        for p in sequence:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 1e-12:
                chain.pop()
            chain.append(p)
        return chain[:-1]
    hull = half(unique) + half(reversed(unique))
    return [np.array(p) for p in hull]


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _distance_to_segment(a, b):
    """Distance (m) from the origin to the segment a-b."""
    edge = b - a
    length2 = float(edge @ edge)
    t = 0.0 if length2 == 0.0 else min(1.0, max(0.0, float(-a @ edge) / length2))
    return float(np.linalg.norm(a + t * edge))


class ForceDistribution:
    """
    Least-norm foot forces inside friction cones (see module docstring).

    Parameters
    ----------
    friction_coefficient : float
        mu of the cones (take it below the ground's: a margin against slip).
    max_normal_force : float
        Largest normal force one leg may be asked for (N).
    balance_moments : bool
        Balance the moments too (a free body); False for a body whose moments are carried
        otherwise (the rig on its rails): then only the force is shared.
    tolerance : float
        Residual (N, and N m / MOMENT_LENGTH) below which the wrench counts as balanced.

    """

    def __init__(self, friction_coefficient=0.5, max_normal_force=100.0, balance_moments=True,
                 tolerance=0.05):
        if not (math.isfinite(friction_coefficient) and friction_coefficient > 0.0):
            raise ValueError(f'friction_coefficient must be positive, got {friction_coefficient}')
        if not (math.isfinite(max_normal_force) and max_normal_force > 0.0):
            raise ValueError(f'max_normal_force must be positive, got {max_normal_force}')
        self.friction_coefficient = float(friction_coefficient)
        self.max_normal_force = float(max_normal_force)
        self.balance_moments = bool(balance_moments)
        self.tolerance = float(tolerance)
        mu = self.friction_coefficient
        self.edges = np.array([[mu, 0.0, 1.0], [-mu, 0.0, 1.0], [0.0, mu, 1.0], [0.0, -mu, 1.0]]).T
        """The pyramid's edges as columns (3, 4)."""

    def solve(self, positions, weights, force, moment=(0.0, 0.0, 0.0), min_normal=None):
        """
        Return the :class:`Distribution` for the feet ``positions`` ``{leg: r}`` (m).

        ``weights`` ``{leg: w}`` (legs with w <= 0 carry nothing), ``force`` and ``moment`` the
        wrench the feet must put on the body (N, N m, about the centre of mass), ``min_normal``
        ``{leg: least normal force}`` (N). Raises ValueError on non-finite input.
        """
        force = np.asarray(force, dtype=float)
        moment = np.asarray(moment, dtype=float)
        min_normal = dict(min_normal or {})
        legs = [leg for leg, w in weights.items() if w > 0.0]
        stacked = np.array([positions[leg] for leg in legs], dtype=float).reshape(-1, 3)
        if not all(np.isfinite(v).all() for v in (force, moment, stacked)) or \
                not all(math.isfinite(weights[leg]) for leg in legs):
            raise ValueError('force distribution needs finite positions, weights and wrench')
        margin = support_margin(stacked[:, :2])
        if not legs:
            return Distribution({}, np.r_[force, moment], not force.any() and not moment.any(),
                                margin)
        floors = np.array([min(max(min_normal.get(leg, 0.0), 0.0), self.max_normal_force)
                           for leg in legs])
        wrench_rows = self._balance_rows(stacked)           # (6, 3n) maps forces to the wrench
        wanted = np.concatenate([force, moment / MOMENT_LENGTH])
        rows, target = (wrench_rows, wanted) if self.balance_moments else \
            (wrench_rows[:3], wanted[:3])
        shares = np.repeat([max(weights[leg], LEAST_WEIGHT) for leg in legs], 3)
        spread = rows * shares                              # A W
        forces = shares * (rows.T @ np.linalg.solve(
            spread @ rows.T + np.eye(len(rows)) / BALANCE_WEIGHT ** 2, target))
        if np.max(np.abs(rows @ forces - target)) > self.tolerance or \
                not self._inside_inner_set(forces, floors):
            forces = self._bounded_forces(legs, rows, target, shares, floors)
        achieved = wrench_rows @ forces
        residual = np.concatenate([force - achieved[:3], moment - achieved[3:] * MOMENT_LENGTH])
        balanced = bool(np.max(np.abs(target - rows @ forces)) <= self.tolerance)
        return Distribution({leg: forces[3 * i:3 * i + 3] for i, leg in enumerate(legs)},
                            residual, balanced, margin)

    def _inside_inner_set(self, forces, floors):
        """
        Tell whether every force is a sum of the pyramid's edges with lambdas in their bounds.

        With ``a = |f_x| / mu + |f_y| / mu`` and ``s = f_z - f_min``: ``a <= s <= f_max -
        f_min - a`` (the edge pairs split ``s`` within ``[0, (f_max - f_min) / 4]`` each).
        """
        tangential = (np.abs(forces[0::3]) + np.abs(forces[1::3])) / self.friction_coefficient
        lift = forces[2::3] - floors
        return bool(np.all(tangential <= lift) and
                    np.all(lift + tangential <= self.max_normal_force - floors))

    def _bounded_forces(self, legs, rows, target, shares, floors):
        """Solve the bounded least-squares problem over the edges' lambdas (BVLS)."""
        n = len(legs)
        base = np.zeros(3 * n)
        base[2::3] = floors
        edges = np.kron(np.eye(n), self.edges)              # (3n, 4n): lambda -> forces
        norm_rows = np.diag(1.0 / np.sqrt(shares))
        matrix = np.vstack([BALANCE_WEIGHT * rows @ edges, norm_rows @ edges])
        rhs = np.concatenate([BALANCE_WEIGHT * (target - rows @ base), -norm_rows @ base])
        upper = np.repeat((self.max_normal_force - floors) / 4.0, 4)
        lower = np.zeros_like(upper)
        upper = np.maximum(upper, 1e-12)                   # a leg at its limit: lambda fixed at 0
        solution = lsq_linear(matrix, rhs, bounds=(lower, upper), method='bvls').x
        return base + edges @ solution

    @staticmethod
    def _balance_rows(positions):
        """Rows mapping the stacked forces to ``(sum f, sum r x f / MOMENT_LENGTH)`` (6, 3n)."""
        n = len(positions)
        rows = np.zeros((6, 3 * n))
        rows[:3] = np.tile(np.eye(3), n)
        x, y, z = (positions[:, k] / MOMENT_LENGTH for k in range(3))
        rows[3, 1::3], rows[3, 2::3] = -z, y                # r x f, row by row
        rows[4, 0::3], rows[4, 2::3] = z, -x
        rows[5, 0::3], rows[5, 1::3] = -y, x
        return rows


def inside_cone(force, friction_coefficient, slack=1e-9):
    """Tell whether ``force`` (N, z the normal) lies in the cone ``|f_t| <= mu f_z``."""
    force = np.asarray(force, dtype=float)
    return bool(force[2] >= -slack and
                math.hypot(force[0], force[1]) <= friction_coefficient * force[2] + slack)
