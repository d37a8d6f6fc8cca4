"""Declaring and reading a node's parameters from its table (rclpy)."""

from __future__ import annotations

from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter

from .parameters import ParameterSpec

_ARRAY_TYPES = {'strings': Parameter.Type.STRING_ARRAY, 'floats': Parameter.Type.DOUBLE_ARRAY}
_SCALAR_TYPES = {float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER,
                 bool: Parameter.Type.BOOL, str: Parameter.Type.STRING}


def declare(node, specs: dict[str, ParameterSpec], where: str = '',
            defaults: dict | None = None) -> dict:
    """Declare every parameter of ``specs`` on ``node``; return the checked values.

    A parameter without a default (and arrays, which ROS cannot type when
    empty) is declared by type and reads None when unset; ``defaults``
    overrides a table default where ROS needs another encoding (e.g.
    ``leave_time`` = ``topics.STAYS`` for "stays").  Raises
    :class:`~.parameters.ParameterError`.
    """
    defaults = defaults or {}
    values = {}
    for name, spec in specs.items():
        default = defaults.get(name, spec.default)
        if spec.kind in _ARRAY_TYPES:
            node.declare_parameter(name, _ARRAY_TYPES[spec.kind])
        elif default is None:
            node.declare_parameter(name, _SCALAR_TYPES[spec.kind])
        else:
            node.declare_parameter(name, spec.kind(default))
        try:
            value = node.get_parameter(name).value
        except ParameterUninitializedException:
            value = None
        if spec.kind in _ARRAY_TYPES:
            values[name] = list(value or [])
        elif name in defaults and value == defaults[name]:
            values[name] = spec.default        # the encoded default: the table's value
        else:
            values[name] = spec.check(value, where)
    return values
