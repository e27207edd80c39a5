"""Every component's options as one frozen dataclass, and how a mapping of CLI values becomes one.

A component class may declare ``Options`` (a frozen dataclass whose fields are its constructor's keyword
options); otherwise :func:`options_type` derives it from the constructor, once per class: one field per
parameter with the same name and default, except the live objects listed in ``cls.resources`` (such as
``world`` or ``gripper``), which :meth:`~grasptune_sdk.plugins.Registry.make` passes separately.

:func:`build_options` turns a mapping (``--arm-opt KEY=VALUE`` pairs, eval flags) into that dataclass:
an unknown key or a missing required option is an :class:`~grasptune_sdk.errors.InvalidInputError` naming
the key and the accepted ones; a text value for a numeric option becomes that number, and a JSON object for
an option whose default is a dataclass replaces those fields of the default.
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
from typing import Any, Mapping

from .errors import InvalidInputError

_DERIVED: dict[type, type] = {}


def resources_of(cls: type) -> tuple[str, ...]:
    """The live objects ``cls`` takes besides its options (``cls.resources``, default none)."""
    return tuple(getattr(cls, "resources", ()))


def options_type(cls: type) -> type:
    """``cls.Options`` when the class declares one, else the frozen dataclass derived from its constructor."""
    declared = cls.__dict__.get("Options")
    if declared is not None:
        if not (dataclasses.is_dataclass(declared) and declared.__dataclass_params__.frozen):
            raise TypeError(f"{cls.__name__}.Options must be a frozen dataclass")
        return declared
    if cls not in _DERIVED:
        _DERIVED[cls] = _derive(cls)
    return _DERIVED[cls]


def _derive(cls: type) -> type:
    skip = set(resources_of(cls))
    params = [] if cls.__init__ is object.__init__ else list(inspect.signature(cls.__init__).parameters.values())[1:]
    fields: list[tuple] = []
    for p in params:
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) or p.name in skip:
            continue
        annotation = p.annotation if p.annotation is not inspect.Parameter.empty else Any
        if p.default is inspect.Parameter.empty:
            fields.append((p.name, annotation))
        elif getattr(type(p.default), "__hash__", None) is None:  # lists, dicts, mutable dataclasses
            fields.append((p.name, annotation, dataclasses.field(default_factory=lambda d=p.default: copy.deepcopy(d))))
        else:
            fields.append((p.name, annotation, dataclasses.field(default=p.default)))
    required = [f for f in fields if len(f) == 2]
    optional = [f for f in fields if len(f) == 3]
    return dataclasses.make_dataclass(f"{cls.__name__}Options", required + optional, frozen=True,
                                      namespace={"__doc__": f"Options of {cls.__module__}.{cls.__qualname__} "
                                                            "(its constructor's keyword parameters)."})


def field_names(options_cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(options_cls))


def _coerce(where: str, f: dataclasses.Field, value: Any) -> Any:
    default = f.default if f.default is not dataclasses.MISSING else (
        f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
    if isinstance(value, str) and isinstance(default, (int, float)) and not isinstance(default, bool):
        try:
            return type(default)(value)
        except ValueError:
            raise InvalidInputError(f"{where} {f.name}", value, f"a {type(default).__name__}") from None
    if isinstance(value, dict) and dataclasses.is_dataclass(default) and not isinstance(default, type):
        try:
            return dataclasses.replace(default, **value)
        except TypeError as exc:
            names = ", ".join(x.name for x in dataclasses.fields(default))
            raise InvalidInputError(f"{where} {f.name}", value, f"an object with fields of {names}", str(exc)) from None
    return value


def build_options(options_cls: type, values: Any, where: str) -> Any:
    """An ``options_cls`` instance from None (defaults), an instance (as is) or a mapping of field values."""
    if values is None:
        values = {}
    if isinstance(values, options_cls):
        return values
    if not isinstance(values, Mapping):
        raise InvalidInputError(f"{where} options", type(values).__name__, f"a {options_cls.__name__} or a mapping")
    fields = {f.name: f for f in dataclasses.fields(options_cls)}
    unknown = [k for k in values if k not in fields]
    if unknown:
        raise InvalidInputError(f"{where} option", unknown[0], f"one of: {', '.join(fields) or 'none (it takes no options)'}")
    missing = [n for n, f in fields.items() if n not in values and f.default is dataclasses.MISSING
               and f.default_factory is dataclasses.MISSING]
    if missing:
        raise InvalidInputError(where, "nothing", f"a value for its required option {missing[0]!r}")
    return options_cls(**{k: _coerce(where, fields[k], v) for k, v in values.items()})


def as_kwargs(options: Any) -> dict[str, Any]:
    """The dataclass's fields as constructor keyword arguments (not deep-copied: the values are passed as given)."""
    return {f.name: getattr(options, f.name) for f in dataclasses.fields(options)}
