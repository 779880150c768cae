"""Typed records: the fields of a per-tick record declared once, with their units and meaning.

A :class:`RecordLayout` is an ordered tuple of :class:`Field` s. Whoever produces part of a
record (the runner, the controller, a gait scheduler) declares its fields; the layout gives each
a column in one preallocated ``(size,)`` float64 array that the producer fills every tick, and
everything downstream is generated from it: the log's message schema (``fistool.log.schema``),
the JSON schema a decoded message validates against, the reference in ``docs/log-schema.md``,
and the DataFrame columns the analysis reads. A renamed or missing field is then a failure at
the one place that reads it, never a silently empty column.

Column names are dotted paths (``base.pos.x``, ``foot.LF.force.z``); an array field's items are
``name.0`` .. ``name.{n-1}``. This module is pure Python and numpy, so every layer may use it.
"""

from __future__ import annotations

import fnmatch
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

Kind = Literal["float", "int"]
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Field:
    """One leaf of a record.

    Attributes:
        name: dotted path of the leaf, e.g. ``base.pos.x``; each part a name (letters, digits,
            ``_``, ``-``), not a bare number.
        unit: SI unit of the value (``m``, ``N``, ``rad/s``; ``1`` for a pure number, ``""`` for
            a flag, count or index).
        doc: what the value is, in a few words.
        kind: ``float`` (stored as 32-bit float; NaN where undefined) or ``int`` (32-bit).
        count: 0 for a scalar; ``n > 0`` for an array of ``n`` values (columns ``name.0`` ..).
        labels: for an ``int`` field that names one of a few things (a surface): the names,
            indexed by the value; readers show the name.
    """

    name: str
    unit: str = ""
    doc: str = ""
    kind: Kind = "float"
    count: int = 0
    labels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        parts = self.name.split(".")
        if not all(p and not p.isdigit() and re.fullmatch(r"[A-Za-z0-9_\-]+", p) for p in parts):
            raise ValueError(f"record field name {self.name!r}: parts must be names")
        if self.kind not in ("float", "int") or self.count < 0:
            raise ValueError(f"record field {self.name!r}: bad kind or count")
        if self.labels and self.kind != "int":
            raise ValueError(f"record field {self.name!r}: only int fields have labels")

    @property
    def width(self) -> int:
        """Columns this field takes."""
        return self.count or 1

    @property
    def columns(self) -> list[str]:
        if not self.count:
            return [self.name]
        return [f"{self.name}.{i}" for i in range(self.count)]


def vector(name: str, unit: str, doc: str, axes: str = "xyz") -> list[Field]:
    """A vector as one scalar field per axis (``name.x``, ``name.y``, ``name.z``)."""
    return [Field(f"{name}.{a}", unit, f"{doc}, {a}") for a in axes]


def per_leg(prefix: str, legs: Sequence[str], fields: Iterable[Field]) -> list[Field]:
    """``fields`` repeated for each leg as ``{prefix}.{leg}.{field}``, leg by leg."""
    fields = list(fields)
    return [
        Field(f"{prefix}.{leg}.{f.name}", f.unit, f.doc, f.kind, f.count, f.labels)
        for leg in legs
        for f in fields
    ]


def prefixed(prefix: str, fields: Iterable[Field]) -> list[Field]:
    return [Field(f"{prefix}.{f.name}", f.unit, f.doc, f.kind, f.count, f.labels) for f in fields]


@dataclass(frozen=True)
class RecordLayout:
    """The fields of a record, in order, and where each sits in the record's value array."""

    fields: tuple[Field, ...]

    def __post_init__(self) -> None:
        names = [f.name for f in self.fields]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"record fields declared twice: {', '.join(dup)}")
        leaves = set(names)
        for n in names:  # a leaf cannot also be a node ("a.b" and "a.b.c")
            parts = n.split(".")
            for i in range(1, len(parts)):
                if ".".join(parts[:i]) in leaves:
                    raise ValueError(
                        f"record field {'.'.join(parts[:i])!r} is also a node of {n!r}"
                    )

    @property
    def columns(self) -> list[str]:
        return [c for f in self.fields for c in f.columns]

    @property
    def size(self) -> int:
        return sum(f.width for f in self.fields)

    @property
    def int_columns(self) -> NDArray[np.intp]:
        """Indices of the columns stored as integers."""
        out: list[int] = []
        at = 0
        for f in self.fields:
            if f.kind == "int":
                out += range(at, at + f.width)
            at += f.width
        return np.array(out, dtype=np.intp)

    def cols(self, pattern: str) -> NDArray[np.intp]:
        """Columns of the fields matching ``pattern`` (``*`` matches one path part), in layout
        order, array items expanded: ``cols("foot.*.force.*")`` is every leg's force, leg by leg."""
        rx = re.compile(fnmatch.translate(pattern).replace(".*", "[^.]*"))
        out: list[int] = []
        at = 0
        for f in self.fields:
            if rx.fullmatch(f.name):
                out += range(at, at + f.width)
            at += f.width
        if not out:
            raise KeyError(f"no record field matches {pattern!r}")
        return np.array(out, dtype=np.intp)

    def tree(self) -> dict[str, Any]:
        """The layout as nested dicts: nodes by path part, :class:`Field` s at the leaves."""
        root: dict[str, Any] = {}
        for f in self.fields:
            node = root
            *parents, leaf = f.name.split(".")
            for p in parents:
                node = node.setdefault(p, {})
            node[leaf] = f
        return root

    def unflatten(self, values: Sequence[float]) -> dict[str, Any]:
        """One record's values (layout order) as nested dicts: floats, ints and lists."""
        out: dict[str, Any] = {}
        at = 0
        for f in self.fields:
            node = out
            *parents, leaf = f.name.split(".")
            for p in parents:
                node = node.setdefault(p, {})
            if f.labels:
                vals: list[Any] = [f.labels[int(v)] for v in values[at : at + f.width]]
            else:
                cast = int if f.kind == "int" else float
                vals = [cast(v) for v in values[at : at + f.width]]
            node[leaf] = vals if f.count else vals[0]
            at += f.width
        return out

    def json_schema(self, title: str) -> dict[str, Any]:
        """JSON schema of a decoded record (:meth:`unflatten`'s shape); NaN floats allowed."""

        def node(tree: dict[str, Any]) -> dict[str, Any]:
            props = {k: leaf(v) if isinstance(v, Field) else node(v) for k, v in tree.items()}
            return {
                "type": "object",
                "properties": props,
                "required": list(props),
                "additionalProperties": False,
            }

        def leaf(f: Field) -> dict[str, Any]:
            one: dict[str, Any] = {"type": "integer" if f.kind == "int" else "number"}
            if f.labels:
                one = {"type": "string", "enum": list(f.labels)}
            desc = f.doc + (f" [{f.unit}]" if f.unit else "")
            if f.count:
                return {
                    "type": "array",
                    "items": one,
                    "minItems": f.count,
                    "maxItems": f.count,
                    "description": desc,
                }
            return {**one, "description": desc}

        out = node(self.tree())
        out["title"] = title
        return out

    def markdown(self) -> str:
        """A reference table of the fields: column, unit, kind, meaning."""
        rows = ["| field | unit | type | meaning |", "|---|---|---|---|"]
        for f in self.fields:
            name = f"{f.name}.0..{f.count - 1}" if f.count else f.name
            kind = ("int32" if f.kind == "int" else "float32") + (f"[{f.count}]" if f.count else "")
            doc = f.doc + (f" (labels: {', '.join(repr(x) for x in f.labels)})" if f.labels else "")
            rows.append(f"| `{name}` | {f.unit or '-'} | {kind} | {doc} |")
        return "\n".join(rows)

    def to_json(self) -> list[dict[str, Any]]:
        return [{**f.__dict__, "labels": list(f.labels)} for f in self.fields]

    @classmethod
    def from_json(cls, data: list[dict[str, Any]]) -> RecordLayout:
        return cls(tuple(Field(**{**d, "labels": tuple(d.get("labels", ()))}) for d in data))


def identifier(name: str) -> str:
    """``name`` as a schema identifier (``-`` and other characters become ``_``)."""
    out = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return out if _IDENT.match(out) else f"_{out}"
