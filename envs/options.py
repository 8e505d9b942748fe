"""Game options: every option is consumed or rejected with an error that names it."""

from __future__ import annotations

import dataclasses
import typing
from typing import Any, Literal, get_args, get_origin


def free(default: Any, lo: float, hi: float, unit: str = "") -> Any:
    """A calibratable option's field: `default`, valid within [lo, hi] `unit` (None too where its type
    allows None); `parse_options` rejects a value outside it."""
    return dataclasses.field(default=default, metadata={"range": (lo, hi), "unit": unit})


def free_options(cls: type) -> dict[str, dataclasses.Field]:
    """The calibratable options of an options dataclass (those made with `free`), by name."""
    return {f.name: f for f in dataclasses.fields(cls) if "range" in f.metadata}


def range_text(f: dataclasses.Field) -> str:
    """A ranged field's range as the games' documentation writes it, e.g. "[1, 3] m/s"."""
    lo, hi = f.metadata["range"]
    return f"[{lo:g}, {hi:g}] {f.metadata['unit']}".rstrip()


def parse_options(cls: type, options: dict[str, Any]):
    """Build the options dataclass `cls` from keyword options, rejecting unknown or ill-typed ones,
    values outside a field's range (`free`), and options that the other options' values leave unused
    (`cls.inapplicable()`: name -> the setting under which it applies)."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(options) - set(fields))
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown option(s) {', '.join(map(repr, unknown))}; "
                         f"valid options: {', '.join(sorted(fields))}")
    hints = typing.get_type_hints(cls)
    values = {}
    for name, value in options.items():
        values[name] = value = _check(name, value, hints[name])
        bounds = fields[name].metadata.get("range")
        if bounds is not None and value is not None and not bounds[0] <= value <= bounds[1]:
            raise ValueError(f"option {name!r}: {value!r} is outside its range {range_text(fields[name])}")
    obj = cls(**values)
    validate = getattr(obj, "validate", None)
    if validate is not None:
        validate()
    unused = getattr(obj, "inapplicable", dict)()
    for name in sorted(set(options) & set(unused)):
        raise ValueError(f"option {name!r} applies only with {unused[name]}")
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
