# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Declare a node's parameters from one table, and validate changes in one callback.

Each :class:`ParameterSpec` gives the default, a description, a range (enforced by rclpy before
the callback: out-of-range values are refused with a reason; a core parameter's default and
range come from its field, :meth:`ParameterSpec.of`), optional choices, and whether the
parameter is structural (read-only once the node runs). :func:`declare` returns the values;
:func:`validating_callback` refuses a set of changes as a whole when any value is invalid (it
changes nothing); :func:`applying_callback` hands a set to the node once rclpy has stored it.
:class:`ParameterLog` counts the changes a node accepted and refused, whoever refused them, for
its ``/diagnostics``.
"""

from dataclasses import dataclass

from hexapod_compliance.bounds import bounds_of
from hexapod_compliance.nodes.messages import diagnostic_status, NewCounts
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

    @classmethod
    def of(cls, core, name, description, **options):
        """Return the spec of ``core``'s bounded field ``name``: its default and range."""
        default, low, high = bounds_of(core, name)
        return cls(name, default, description, low, high, **options)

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
        """Return None when ``value`` is one of the choices (if any), else the reason."""
        if self.choices and value not in self.choices:
            return f'{self.name} must be one of {self.choices}, got {value!r}'
        return None

    def refusal(self, value):
        """
        Return why rclpy or the node would refuse ``value``, or None: type, range, choices.

        What a set on a running node checks, for values given before any node runs (an
        experiment's ``--set``).
        """
        kind = type(self.default)
        if not (type(value) is kind or (kind is float and type(value) is int)):
            return f'{self.name} takes a {kind.__name__}, got {value!r}'
        if self.low is not None and not self.low <= value <= self.high:
            return f'{self.name} must lie in [{self.low:g}, {self.high:g}], got {value!r}'
        return self.check(value)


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


def validating_callback(specs, check=None):
    """
    Build an on-set-parameters callback for ``specs``: it validates, it changes nothing.

    ``check(changes)`` receives ``{name: value}`` of the set's changes that passed their specs;
    it raises :class:`ValueError` to refuse them (its message becomes the reason), e.g. when
    values are fine alone but not together. Parameters not in ``specs`` (such as
    ``use_sim_time``) pass.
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
        if changes and check is not None:
            try:
                check(changes)
            except ValueError as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)
    return callback


def applying_callback(specs, apply):
    """
    Build a post-set-parameters callback: ``apply(changes)`` once rclpy has stored a set.

    ``changes`` is ``{name: value}`` of the set's parameters in ``specs``. Applied after the
    set, so a set refused by any check (rclpy's or the node's) changes nothing.
    """
    names = {spec.name for spec in specs}

    def callback(parameters):
        changes = {p.name: p.value for p in parameters if p.name in names}
        if changes:
            apply(changes)
    return callback


def handle_parameters(node, specs, check=None, apply=None):
    """Validate the sets of ``specs``' parameters on set (``check``) and ``apply`` them after."""
    node.add_on_set_parameters_callback(validating_callback(specs, check))
    if apply is not None:
        node.add_post_set_parameters_callback(applying_callback(specs, apply))


class ParameterLog:
    """
    Count a node's parameter sets, accepted and refused, and report them as a status.

    rclpy refuses some sets before any on-set callback runs (read-only, wrong type, outside
    the range, not declared), so a refusal is told by rclpy's pre-set and post-set callbacks:
    a set whose post-set callback did not follow its pre-set one was refused. The callbacks run
    in the node's executor, so a set has finished when the next one starts or a report is made
    (single-threaded executors, as every node here). A refusal between two reports is latched
    until reported (level WARN once), named ``<node>: parameters``.

    Parameters
    ----------
    node : rclpy.node.Node
        The node, with its parameters declared.
    specs : list of ParameterSpec, optional
        Its live parameters, validated on set (``check``, :func:`validating_callback`: the
        reason it gives is kept) and applied after (``apply``, :func:`applying_callback`).
    check, apply : callable, optional

    """

    def __init__(self, node, specs=(), check=None, apply=None):
        self.node = node
        self.accepted = 0
        self.refused = 0
        self.last_refusal = ''
        self._pending = None            # the set under way: its parameters
        self._reason = None             # why ``validate`` refused it, if it did
        self._reported = NewCounts()
        self._validate = validating_callback(specs, check)
        node.add_pre_set_parameters_callback(self._before_set)
        if specs:
            node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._after_set)
        if specs and apply is not None:
            node.add_post_set_parameters_callback(applying_callback(specs, apply))

    def _before_set(self, parameters):
        self._settle()
        self._pending, self._reason = list(parameters), None
        return parameters

    def _on_set(self, parameters):
        result = self._validate(parameters)
        if not result.successful:
            self._reason = result.reason
        return result

    def _after_set(self, parameters):
        self._pending = None
        self.accepted += 1

    def _settle(self):
        """Count the set under way as refused: it ended without its post-set callback."""
        if self._pending is None:
            return
        values = ', '.join(f'{p.name} = {p.value!r:.40}' for p in self._pending)
        reason = self._reason or '; '.join(self._descriptor_refusal(p) for p in self._pending)
        self.refused += 1
        self.last_refusal = f'{values}: {reason}'
        self._pending = None

    def _descriptor_refusal(self, parameter):
        """Say which of rclpy's checks ``parameter`` fails (it gives no reason to callbacks)."""
        if not self.node.has_parameter(parameter.name):
            return f'{parameter.name} is not declared'
        if self.node.describe_parameter(parameter.name).read_only:
            return f'{parameter.name} is read-only'
        if parameter.type_ != self.node.get_parameter(parameter.name).type_:
            return f'{parameter.name} is of another type'
        return f'{parameter.name} is outside its range'

    def status(self):
        """Return the ``<node>: parameters`` status: WARN after a refusal since the last one."""
        self._settle()
        new = self._reported.since_last({'refused': self.refused}).get('refused')
        level, message = (1, f'{new} parameter set{"s" if new > 1 else ""} refused since the '
                             f'last report; the last: {self.last_refusal}') if new else (0, 'ok')
        name = self.node.get_name()
        return diagnostic_status(level, f'{name}: parameters', message, name,
                                 {'accepted': self.accepted, 'refused': self.refused,
                                  'last_refusal': self.last_refusal})


TRIGGERS = ('timer', 'force')
"""What runs a node's cycles (its ``trigger``): a timer, or each filtered force message.

``force`` steps once for each sample, as the lockstep run does; a timer on the node's clock
misses samples and answers others twice as the graph's delivery jitters, but answers the newest
sample when they come late (docs/decisions.md, "The gait and the controller on the samples")."""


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
