"""Parameters with descriptors and ranges, and a helper to validate updates in one place."""
from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def declare(node, name: str, default, description: str, *, low=None, high=None, choices=None,
            read_only: bool = False):
    """Declare a parameter whose descriptor carries its meaning and range; returns its current value.

    Ranges are enforced by rclpy itself (a set outside them fails with a reason); `choices` (strings)
    are listed in the descriptor and must be checked by the node's on-set callback (see `check_choice`).
    """
    kind = type(default)
    desc = ParameterDescriptor(description=description, type=_TYPES[kind], read_only=read_only)
    if choices is not None:
        desc.additional_constraints = "one of: " + ", ".join(choices)
    if low is not None and high is not None:
        if kind is float:
            desc.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
        elif kind is int:
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    return node.declare_parameter(name, default, desc).value


def check_choice(param, choices) -> str | None:
    """None if the string parameter is one of `choices`, else the reason to reject it."""
    if param.value not in choices:
        return f"{param.name}={param.value!r} is not one of {', '.join(choices)}"
    return None
