# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Each parameter's bounds, stated once: on the core's dataclass field, read by the nodes.

A core parameter set (a frozen dataclass) declares ``name: float = bounded(default, low, high)``;
its ``validated()`` calls :func:`check_bounds`, and a node's parameter declaration takes the
same default and range from the field (``ParameterSpec.of``), which rclpy enforces on set.
It derives from :class:`ParameterSet` to be built from a node's parameter mapping. No ROS here.
"""

from dataclasses import field, fields, MISSING
import math


def bounded(default, low, high):
    """Return a dataclass field of ``default`` whose values must lie in ``[low, high]``."""
    return field(default=default, metadata={'bounds': (low, high)})


def bounds_of(cls, name):
    """Return ``(default, low, high)`` of field ``name`` of dataclass ``cls``."""
    item = next(item for item in fields(cls) if item.name == name)
    if 'bounds' not in item.metadata or item.default is MISSING:
        raise KeyError(f'{cls.__name__}.{name} has no bounds')
    return (item.default, *item.metadata['bounds'])


class ParameterSet:
    """A dataclass built from a parameter mapping: ``cls.from_mapping(values)``."""

    @classmethod
    def from_mapping(cls, values):
        """
        Return ``cls`` of the entries of ``values`` that name its fields; other keys are ignored.

        A float field takes ``float(value)`` and a tuple field a tuple of floats, since a
        parameter file may write ``10000`` for 10000.0 and a list for a vector.
        """
        kinds = {item.name: item.type for item in fields(cls)}
        return cls(**{name: _as_field(kinds[name], value)
                      for name, value in values.items() if name in kinds})


def _as_field(kind, value):
    if kind is float:
        return float(value)
    if kind is tuple:
        return tuple(float(item) for item in value)
    return value


def check_bounds(instance):
    """Raise :class:`ValueError` naming the first float that is not finite or out of bounds."""
    for item in fields(instance):
        value = getattr(instance, item.name)
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f'{item.name} must be finite, got {value}')
        if 'bounds' in item.metadata:
            low, high = item.metadata['bounds']
            if not low <= value <= high:
                raise ValueError(f'{item.name} must lie in [{low:g}, {high:g}], got {value}')
