"""Parameters declared on a dataclass: one field, one ROS 2 parameter.

navlab's nodes keep their parameters in dataclasses (``RPPParams``, ``InflationParams``, ...).
:func:`param` puts the descriptor on the field, and :func:`declare_dataclass` declares every
field of such a class on a node, taking overrides from a parameter file::

    @dataclass
    class ControllerServerParams:
        controller_frequency: float = param(20.0, "Rate of the control loop (Hz)",
                                            range=(0.1, 100.0))

    declare_dataclass(node.parameters, ControllerServerParams, block, prefix="")
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any, Mapping

from core.parameters.node_parameters import NodeParameters
from core.parameters.rcl_interfaces import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                            ParameterType, array_of, type_of)

_METADATA_KEY = "ros_parameter"

_SCALARS = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
            float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def param(default: Any, description: str = "", *, range: tuple | None = None,
          read_only: bool = False, constraints: str = "") -> Any:
    """A dataclass field that is a ROS 2 parameter.

    ``range`` is ``(from, to)`` or ``(from, to, step)``: a FloatingPointRange for a float
    field, an IntegerRange for an int one. ``read_only`` parameters take their value from the
    file at start and refuse every later set. ``constraints`` are additional constraints in
    words (``"must not exceed max_vel_x"``)."""
    meta = {_METADATA_KEY: {"description": description, "range": range, "read_only": read_only,
                            "constraints": constraints}}
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda: list(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def parameter_type(annotation: Any, default: Any) -> ParameterType:
    """The ROS 2 type of a dataclass field from its annotation (``float``, ``list[str]``, ...)."""
    if annotation in _SCALARS:
        return _SCALARS[annotation]
    origin = typing.get_origin(annotation)
    if origin in (list, tuple):
        args = typing.get_args(annotation)
        if args and args[0] in _SCALARS:
            return array_of(_SCALARS[args[0]])
    return type_of(default)


def descriptor_of(f: dataclasses.Field, annotation: Any, default: Any, name: str) -> ParameterDescriptor:
    """The descriptor of one dataclass field (``name`` is its full dotted name)."""
    meta = f.metadata.get(_METADATA_KEY, {})
    ptype = parameter_type(annotation, default)
    descriptor = ParameterDescriptor(name=name, type=ptype, description=meta.get("description", ""),
                                     additional_constraints=meta.get("constraints", ""),
                                     read_only=meta.get("read_only", False))
    bounds = meta.get("range")
    if bounds is not None:
        lo, hi, *step = bounds
        if ptype.element is ParameterType.PARAMETER_INTEGER:
            descriptor.integer_range = [IntegerRange(int(lo), int(hi), int(step[0]) if step else 0)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(float(lo), float(hi),
                                                                  float(step[0]) if step else 0.0)]
    return descriptor


def declare_dataclass(node: NodeParameters, cls: type, overrides: Mapping[str, Any] | None = None,
                      prefix: str = "", where: Any = None) -> Any:
    """Declare every field of dataclass ``cls`` on ``node`` as ``prefix + field``; return an
    instance holding the values (overrides applied).

    ``overrides`` maps full dotted names to values (a :class:`core.io.params.ParameterSet` or a
    dict); ``where(name)`` gives ``file:line`` for an error (``ParameterSet.where``)."""
    hints = typing.get_type_hints(cls)
    defaults = cls()
    overrides = overrides or {}
    kwargs = {}
    for f in dataclasses.fields(cls):
        name = prefix + f.name
        default = getattr(defaults, f.name)
        descriptor = descriptor_of(f, hints.get(f.name), default, name)
        override = overrides[name] if name in overrides else None
        place = where(name) if callable(where) else (where or "")
        kwargs[f.name] = node.declare_parameter(name, default, descriptor, override, place)
    return cls(**kwargs)


def dataclass_from(node: NodeParameters, cls: type, changes: Mapping[str, Any] | None = None,
                   prefix: str = "") -> Any:
    """An instance of ``cls`` from ``node``'s current values, with ``changes`` laid over them
    (the candidate an on-set callback validates before anything is stored)."""
    changes = changes or {}
    kwargs = {}
    for f in dataclasses.fields(cls):
        name = prefix + f.name
        kwargs[f.name] = changes[name] if name in changes else node.get_parameter(name)
    return cls(**kwargs)
