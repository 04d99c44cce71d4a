"""Declaring described parameters, and the checks the nodes' on-set callbacks share."""

import math

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)

from qc_model.choices import not_allowed

__all__ = ['accept', 'check_choice', 'check_finite_array', 'declare', 'parameter_values',
           'refuse']


def declare(node, name, default, description, low=None, high=None, read_only=False,
            choices=None):
    """Declare ``name`` with a descriptor; return its (possibly overridden) value.

    ``low``/``high`` give a range that rclpy itself enforces for float and int parameters;
    ``choices`` only documents a closed set (the node's on-set callback checks it).
    """
    text = description
    if choices is not None:
        text += ' (one of: ' + ', '.join(choices) + ')'
    descriptor = ParameterDescriptor(name=name, description=text, read_only=read_only)
    if low is not None:
        if isinstance(default, float):
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
        else:
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high),
                                                     step=0)]
    return node.declare_parameter(name, default, descriptor).value


def parameter_values(node, changes=()) -> dict:
    """Every declared parameter's value, with ``changes`` (a set request) applied on top:
    what the node's parameters would be if the request were accepted."""
    values = {name: param.value for name, param in node.get_parameters_by_prefix('').items()}
    values.update({p.name: p.value for p in changes})
    return values


def refuse(reason: str) -> SetParametersResult:
    return SetParametersResult(successful=False, reason=reason)


def accept() -> SetParametersResult:
    return SetParametersResult(successful=True)


def check_choice(name, value, choices) -> str:
    """'' if value is one of choices, else a reason naming the value and the allowed ones."""
    return '' if value in choices else not_allowed(name, value, choices)


def check_finite_array(name, values, length) -> str:
    """'' if values holds ``length`` finite numbers, else a reason naming what is wrong."""
    values = list(values)
    if len(values) != length:
        return f'{name} = {values} has {len(values)} elements; it needs exactly {length}'
    bad = [v for v in values if not math.isfinite(v)]
    if bad:
        return f'{name} = {values} holds non-finite values {bad}; all must be finite numbers'
    return ''
