# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Declare a node's parameters from one table, and validate changes in one callback.

Each :class:`ParameterSpec` gives the default, a description, a range (enforced by rclpy before
the callback: out-of-range values are refused with a reason), optional choices, and whether the
parameter is structural (read-only once the node runs). :func:`declare` returns the values;
:func:`validating_callback` refuses a set of changes as a whole when any value is invalid,
and otherwise hands the accepted values to the node.
"""

from dataclasses import dataclass

from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult)


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: name, default, description, and what values it accepts."""

    name: str
    default: object
    description: str
    low: float = None
    high: float = None
    choices: tuple = None
    read_only: bool = False

    def descriptor(self):
        """Return the ParameterDescriptor rclpy enforces (range, read-only)."""
        descriptor = ParameterDescriptor(name=self.name, description=self.description,
                                         read_only=self.read_only)
        if self.choices:
            descriptor.additional_constraints = f'one of {", ".join(self.choices)}'
        if self.low is not None:
            if isinstance(self.default, bool) or not isinstance(self.default, (int, float)):
                raise TypeError(f'{self.name}: a range needs a numeric parameter')
            if isinstance(self.default, int):
                descriptor.integer_range = [IntegerRange(from_value=int(self.low),
                                                         to_value=int(self.high), step=0)]
            else:
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=float(self.low), to_value=float(self.high), step=0.0)]
        return descriptor

    def check(self, value):
        """Return None when ``value`` is acceptable, else the reason it is not."""
        if self.choices and value not in self.choices:
            return f'{self.name} must be one of {self.choices}, got {value!r}'
        return None


def declare(node, specs):
    """Declare every parameter of ``specs`` on ``node``; return ``{name: value}``."""
    values = {}
    for spec in specs:
        value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
        reason = spec.check(value)
        if reason:
            raise ValueError(f'invalid parameter at start-up: {reason}')
        values[spec.name] = value
    return values


def validating_callback(specs, apply):
    """
    Build an on-set-parameters callback for ``specs``.

    ``apply(changes)`` receives ``{name: value}`` of the accepted changes; it may raise
    :class:`ValueError` to refuse them (its message becomes the reason), e.g. when values are
    fine alone but not together. Parameters not in ``specs`` (such as ``use_sim_time``) pass.
    """
    by_name = {spec.name: spec for spec in specs}

    def callback(parameters):
        changes = {}
        for parameter in parameters:
            spec = by_name.get(parameter.name)
            if spec is None:
                continue
            reason = spec.check(parameter.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            changes[parameter.name] = parameter.value
        if changes:
            try:
                apply(changes)
            except ValueError as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)
    return callback


LEGS_HELP = ParameterSpec('legs', ['every leg of the robot'], 'Legs this node serves',
                          read_only=True)
"""How ``legs`` shows in ``--help``; the real default is the robot's legs (``declare_legs``)."""


def declare_legs(node, geometry):
    """Declare ``legs`` (default: every leg of ``geometry``); ValueError for an unknown leg."""
    spec = ParameterSpec('legs', list(geometry.leg_names), LEGS_HELP.description,
                         read_only=True)
    legs = list(declare(node, [spec])['legs'])
    unknown = sorted(set(legs) - set(geometry.leg_names))
    if unknown or not legs:
        raise ValueError(f'legs must be a non-empty subset of {geometry.leg_names}, got {legs}')
    return legs
