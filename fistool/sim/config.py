"""TOML tables to frozen dataclasses, with errors that name the file, the key and the type.

One generic converter serves every configuration dataclass (scenario, controller, gains), so a
new field is validated the moment it is declared: its annotation is the schema.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, TypeVar, get_args, get_origin, get_type_hints

from fistool.errors import FistoolError, ScenarioError

T = TypeVar("T")


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in get_args(tp))
    if origin in (tuple, list):
        args = get_args(tp)
        inner = _type_name(args[0]) if args else "value"
        n = (
            ""
            if (origin is list or (len(args) == 2 and args[1] is Ellipsis))
            else f" of {len(args)}"
        )
        return f"array{n} of {inner}"
    if dataclasses.is_dataclass(tp):
        return "table"
    if tp is type(None):
        return "nothing"
    return {float: "number", int: "integer", str: "string", bool: "true/false"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def convert(value: Any, tp: Any, key: str, file: str) -> Any:
    """``value`` (from TOML) as type ``tp``, or :class:`ScenarioError` naming ``key``."""
    origin = get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        real = [a for a in args if a is not type(None)]
        if len(real) == 1:  # Optional[X]: X's own error is the useful one
            return convert(value, real[0], key, file)
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return convert(value, a, key, file)
            except ScenarioError as err:
                errors.append(err)
        raise ScenarioError(file, key, f"expected {_type_name(tp)}, got {value!r}")
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ScenarioError(file, key, f"expected a table, got {value!r}")
        return from_dict(tp, value, file, key)  # type: ignore[arg-type]
    if origin in (tuple, list):
        if not isinstance(value, list | tuple):
            raise ScenarioError(file, key, f"expected {_type_name(tp)}, got {value!r}")
        args = get_args(tp)
        if origin is tuple and args and not (len(args) == 2 and args[1] is Ellipsis):
            if len(value) != len(args):
                raise ScenarioError(
                    file, key, f"expected {_type_name(tp)}, got {len(value)} values"
                )
            return tuple(
                convert(v, a, f"{key}[{i}]", file)
                for i, (v, a) in enumerate(zip(value, args, strict=True))
            )
        inner = args[0] if args else Any
        out = [convert(v, inner, f"{key}[{i}]", file) for i, v in enumerate(value)]
        return tuple(out) if origin is tuple else out
    if tp is Any:
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(file, key, f"expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(file, key, f"expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(file, key, f"expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(file, key, f"expected a string, got {value!r}")
        return value
    raise ScenarioError(file, key, f"unsupported type {tp}")


def from_dict(cls: type[T], data: dict[str, Any], file: str, prefix: str = "") -> T:
    """An instance of dataclass ``cls`` from a TOML table; unknown keys are errors."""
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    kwargs = {}
    for k, v in data.items():
        key = f"{prefix}.{k}" if prefix else k
        if k not in fields:
            known = ", ".join(sorted(fields))
            raise ScenarioError(file, key, f"unknown key; valid keys here: {known}")
        kwargs[k] = convert(v, hints[k], key, file)
    try:
        return cls(**kwargs)
    except ScenarioError:
        raise
    except FistoolError as err:
        raise ScenarioError(file, prefix or "(top level)", str(err)) from err
    except TypeError as err:  # a required field is missing
        raise ScenarioError(file, prefix or "(top level)", str(err)) from err


def to_dict(obj: Any) -> Any:
    """A dataclass tree as plain TOML/JSON-friendly values (the resolved parameters)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, list | tuple):
        return [to_dict(v) for v in obj]
    return obj


def set_dotted(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``a.b.c = value`` in nested tables, creating tables on the way."""
    parts = dotted.split(".")
    cur = data
    for p in parts[:-1]:
        nxt = cur.get(p)
        if nxt is None:
            nxt = cur[p] = {}
        if not isinstance(nxt, dict):
            raise ScenarioError("--set", dotted, f"{p!r} is not a table")
        cur = nxt
    cur[parts[-1]] = value
