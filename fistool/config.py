"""Configuration files to frozen dataclasses: one reader, one converter, declared valid ranges.

Every TOML file fistool reads (scenarios, suites, robot overrides) goes through
:func:`read_toml`, which refuses what is not a small UTF-8 TOML file with a message naming the
file. One generic converter (:func:`from_dict`) then serves every configuration dataclass, so a
new field is validated the moment it is declared: its annotation is the schema. Floats must be
finite everywhere; a field whose values have a physical range says so in its annotation::

    duration_s: Annotated[float, Bounds(0.0, 3600.0, low_open=True)] = 10.0
    swing_time_s: Positive = 0.25

and the converter refuses anything outside it, naming the key, the value and the range.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import tomllib
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, TypeVar, get_args, get_origin, get_type_hints

from fistool.errors import FistoolError, ParameterError, ScenarioError

T = TypeVar("T")

MAX_CONFIG_BYTES = 1 << 20  # a scenario or suite is a few KB; a larger file is not one


@dataclass(frozen=True)
class Bounds:
    """The valid range of a number: ``low <= v <= high`` (``<`` where the end is open)."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def contains(self, v: float) -> bool:
        if self.low is not None and (v <= self.low if self.low_open else v < self.low):
            return False
        return not (self.high is not None and (v >= self.high if self.high_open else v > self.high))

    def describe(self) -> str:
        lo, hi = self.low, self.high
        if lo is not None and hi is not None:
            return f"in {'(' if self.low_open else '['}{_num(lo)}, {_num(hi)}{')' if self.high_open else ']'}"
        if lo is not None:
            return f"{'>' if self.low_open else '>='} {_num(lo)}"
        if hi is not None:
            return f"{'<' if self.high_open else '<='} {_num(hi)}"
        return "a finite number"


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"


# The ranges most fields share (a field with its own range annotates it in place).
Positive = Annotated[float, Bounds(0.0, low_open=True)]
NonNegative = Annotated[float, Bounds(0.0)]
Fraction = Annotated[float, Bounds(0.0, 1.0)]
PositiveInt = Annotated[int, Bounds(1)]
Seed = Annotated[int, Bounds(0, 2**32 - 1)]  # numpy's seed range
Speed = Annotated[float, Bounds(-20.0, 20.0)]  # m/s: faster than any legged robot walks


@functools.cache
def _declared_bounds(cls: type) -> tuple[tuple[str, tuple[Bounds, ...], bool], ...]:
    """``(field, bounds, is a number)`` of a dataclass's fields, from their annotations."""

    def bounds(tp: Any) -> tuple[Bounds, ...]:
        if get_origin(tp) is Annotated:
            return tuple(m for m in get_args(tp)[1:] if isinstance(m, Bounds))
        if get_origin(tp) in (typing.Union, types.UnionType):
            return tuple(b for a in get_args(tp) for b in bounds(a))
        return ()

    def numeric(tp: Any) -> bool:
        if get_origin(tp) is Annotated:
            return numeric(get_args(tp)[0])
        if get_origin(tp) in (typing.Union, types.UnionType):
            return any(numeric(a) for a in get_args(tp))
        return tp in (float, int)

    hints = get_type_hints(cls, include_extras=True)
    return tuple(
        (f.name, bounds(hints[f.name]), numeric(hints[f.name])) for f in dataclasses.fields(cls)
    )


def check_bounds(obj: Any, prefix: str) -> None:
    """Raise :class:`ParameterError` for the first number of dataclass ``obj`` that is not
    finite or lies outside its declared :class:`Bounds` (for values built in Python; files are
    checked by :func:`convert`, which names the key in the file)."""
    cls: Any = type(obj)  # a class is hashable: the cache keys on it
    for name, bounds, numeric in _declared_bounds(cls):
        v = getattr(obj, name)
        if not numeric or v is None or isinstance(v, bool) or not isinstance(v, int | float):
            continue
        if not math.isfinite(v):
            raise ParameterError(f"{prefix}.{name}", v, "a finite number")
        for b in bounds:
            if not b.contains(v):
                raise ParameterError(f"{prefix}.{name}", v, f"a number {b.describe()}")


def read_toml(path: Path, what: str = "file") -> dict[str, Any]:
    """A small UTF-8 TOML file as a table, or :class:`ScenarioError` naming it and the fix."""
    return parse_toml(read_config_text(path, what), str(path))


def read_config_text(path: Path, what: str = "file") -> str:
    """A configuration file's text: a regular file of at most :data:`MAX_CONFIG_BYTES`, UTF-8."""
    file = str(path)
    try:
        size = path.stat().st_size
        if not path.is_file():
            raise ScenarioError(file, "", f"is not a regular file; give a TOML {what}")
        if size > MAX_CONFIG_BYTES:
            raise ScenarioError(
                file, "", f"{size} bytes: a TOML {what} is at most {MAX_CONFIG_BYTES} bytes"
            )
        raw = path.read_bytes()
    except OSError as err:
        raise ScenarioError(file, "", f"cannot read: {err.strerror or err}") from err
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ScenarioError(
            file, "", f"not UTF-8 text (bad byte at offset {err.start}); save it as UTF-8"
        ) from err
    return text


def parse_toml(text: str, file: str) -> dict[str, Any]:
    """TOML text as a table, or :class:`ScenarioError` naming ``file``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(file, "", f"TOML syntax error: {err}") from err
    except RecursionError as err:
        raise ScenarioError(file, "", "arrays or tables nested too deeply") from err


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Annotated:
        return _type_name(get_args(tp)[0])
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
    if origin is Annotated:
        inner, *meta = get_args(tp)
        out = convert(value, inner, key, file)
        for b in meta:
            if isinstance(b, Bounds) and not b.contains(out):
                kind = "an integer" if inner is int else "a number"
                raise ScenarioError(file, key, f"expected {kind} {b.describe()}, got {out!r}")
        return out
    if origin in (typing.Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        real = [a for a in args if a is not type(None)]
        if len(real) == 1:  # Optional[X]: X's own error is the useful one
            return convert(value, real[0], key, file)
        for a in real:
            try:
                return convert(value, a, key, file)
            except ScenarioError:
                continue
        raise ScenarioError(file, key, f"expected {_type_name(tp)}, got {value!r}")
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ScenarioError(file, key, f"expected a table, got {_short(value)}")
        return from_dict(tp, value, file, key)  # type: ignore[arg-type]
    if origin in (tuple, list):
        if not isinstance(value, list | tuple):
            raise ScenarioError(file, key, f"expected {_type_name(tp)}, got {_short(value)}")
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
            raise ScenarioError(file, key, f"expected a number, got {_short(value)}")
        if not math.isfinite(value):
            raise ScenarioError(file, key, f"expected a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(file, key, f"expected an integer, got {_short(value)}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(file, key, f"expected true or false, got {_short(value)}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(file, key, f"expected a string, got {_short(value)}")
        return value
    raise ScenarioError(file, key, f"unsupported type {tp}")


def _short(value: Any) -> str:
    """``repr`` of a value, cut to a line (a deeply nested array is not worth printing)."""
    try:
        r = repr(value)
    except RecursionError:
        r = f"a deeply nested {type(value).__name__}"
    return r if len(r) <= 80 else r[:77] + "..."


def unknown_key_message(key: str, valid: list[str]) -> str:
    """``unknown key; did you mean 'x'? valid keys here: ...`` (the suggestion when one is close)."""
    close = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
    hint = f"did you mean {close[0]!r}? " if close else ""
    return f"unknown key; {hint}valid keys here: {', '.join(sorted(valid))}"


def from_dict(cls: type[T], data: dict[str, Any], file: str, prefix: str = "") -> T:
    """An instance of dataclass ``cls`` from a TOML table; unknown keys are errors."""
    hints = get_type_hints(cls, include_extras=True)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    kwargs = {}
    for k, v in data.items():
        key = f"{prefix}.{k}" if prefix else k
        if k not in fields:
            raise ScenarioError(file, key, unknown_key_message(k, list(fields)))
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


def set_dotted(data: dict[str, Any], dotted: str, value: Any, source: str = "--set") -> None:
    """Set ``a.b.c = value`` in nested tables, creating tables on the way."""
    parts = dotted.split(".")
    if any(not p for p in parts):
        raise ScenarioError(source, dotted, "empty part in a dotted key; e.g. controller.kind")
    cur = data
    for p in parts[:-1]:
        nxt = cur.get(p)
        if nxt is None:
            nxt = cur[p] = {}
        if not isinstance(nxt, dict):
            raise ScenarioError(source, dotted, f"{p!r} is not a table")
        cur = nxt
    cur[parts[-1]] = value
