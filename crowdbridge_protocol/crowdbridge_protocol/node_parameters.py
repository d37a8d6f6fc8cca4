"""Declaring and reading a node's parameters from its table (rclpy)."""

from __future__ import annotations

from pathlib import Path

import yaml
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter

from .parameters import ParameterError, ParameterSpec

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
    declarations = []
    for name, spec in specs.items():
        default = defaults.get(name, spec.default)
        if spec.kind in _ARRAY_TYPES:
            declarations.append((name, _ARRAY_TYPES[spec.kind]))
        elif default is None:
            declarations.append((name, _SCALAR_TYPES[spec.kind]))
        else:
            declarations.append((name, spec.kind(default), ParameterDescriptor()))
    # one call: one /parameter_events message per node, not one per parameter
    node.declare_parameters('', declarations)
    values = {}
    for name, spec in specs.items():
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


def params_files(argv: list[str]) -> list[str]:
    """The ``--params-file`` arguments of a process's ROS arguments, in order."""
    files, ros = [], False
    for i, arg in enumerate(argv):
        if arg == '--ros-args':
            ros = True
        elif arg == '--':
            ros = False
        elif ros and arg == '--params-file' and i + 1 < len(argv):
            files.append(argv[i + 1])
    return files


class ParameterFiles:
    """The node sections of parameter files, read once, for nodes a process creates.

    rcl gives every node it creates a deep copy of every parameter file of
    the process and scans it (``docs/ros2_notes.md``: 3.5 ms a node for a
    file of 1000 walkers; creating N walker nodes is quadratic in N).  A
    host creates its walker nodes as a component container does
    (rclcpp_components): without the global arguments, each with its own
    parameter overrides, taken from these sections by the rules of rcl:
    the ``/**`` wildcard first, then the node's fully qualified name, the
    later file winning.
    """

    def __init__(self, paths: list[str]):
        self.sections: list[dict] = []
        for path in paths:
            loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
            doc = yaml.load(Path(path).read_text(), Loader=loader) or {}
            if not isinstance(doc, dict):
                raise ParameterError(f'{path}: not a ROS 2 parameter file (no node sections)')
            self.sections.append(doc)

    def overrides(self, fully_qualified_name: str) -> list[Parameter]:
        """The parameter overrides of node ``fully_qualified_name``."""
        values = {}
        for doc in self.sections:
            for key in ('/**', fully_qualified_name):
                section = doc.get(key)
                if isinstance(section, dict):
                    values.update(section.get('ros__parameters') or {})
        return [Parameter(name, value=value) for name, value in values.items()
                if value is not None and value != []]
