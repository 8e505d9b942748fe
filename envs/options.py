"""Game options: every option is consumed or rejected with an error that names it."""

from __future__ import annotations

import dataclasses
import typing
from typing import Any, Literal, get_args, get_origin


def parse_options(cls: type, options: dict[str, Any]):
    """Build the options dataclass `cls` from keyword options, rejecting unknown or ill-typed ones."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(options) - set(fields))
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown option(s) {', '.join(map(repr, unknown))}; "
                         f"valid options: {', '.join(sorted(fields))}")
    hints = typing.get_type_hints(cls)
    values = {}
    for name, value in options.items():
        values[name] = _check(name, value, hints[name])
    obj = cls(**values)
    validate = getattr(obj, "validate", None)
    if validate is not None:
        validate()
    return obj


def _check(name: str, value: Any, hint: Any) -> Any:
    origin = get_origin(hint)
    if origin is Literal:
        allowed = get_args(hint)
        if value not in allowed:
            raise ValueError(f"option {name!r}: {value!r} is not one of {list(allowed)}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"option {name!r}: expected a number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"option {name!r}: expected an integer, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError(f"option {name!r}: expected true/false, got {value!r}")
        return value
    if origin is typing.Union or str(origin) == "<class 'types.UnionType'>":
        if value is None and type(None) in get_args(hint):
            return None
        errors = []
        for arg in get_args(hint):
            if arg is type(None):
                continue
            try:
                return _check(name, value, arg)
            except ValueError as e:
                errors.append(str(e))
        raise ValueError(errors[0] if errors else f"option {name!r}: bad value {value!r}")
    if hint is str:
        if not isinstance(value, str):
            raise ValueError(f"option {name!r}: expected a string, got {value!r}")
        return value
    return value
