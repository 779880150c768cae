"""``summary.json`` as typed records: what `fistool analyze` writes and suites check.

Frozen dataclasses, one per table of the file; each field's metadata holds its meaning (and
unit, in the name's suffix: ``_s``, ``_m``, ``_mps``, ``_rad``, ``_J``). The analysis assembles
its results through :func:`build`, which refuses a missing or undeclared field by its path, so
what is written always matches what is declared; the JSON schema (:func:`json_schema`) and
``docs/summary-schema.md`` (:func:`markdown`) are generated from the same classes, and suite
expectations are checked against them before anything runs (:func:`path_problem`).
"""

from __future__ import annotations

import dataclasses
import difflib
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Union

SCHEMA = "fistool.summary/1"


def doc(text: str) -> Any:
    return field(metadata={"doc": text})


@dataclass(frozen=True)
class Attitude:
    """Base attitude over a span (``fistool/analysis/attitude.py``); null without samples."""

    roll_max_rad: float | None = doc("largest |roll|")
    roll_p95_rad: float | None = doc("95th percentile of |roll|")
    pitch_max_rad: float | None = doc("largest |pitch|")
    pitch_p95_rad: float | None = doc("95th percentile of |pitch|")


@dataclass(frozen=True)
class CostOfTransport:
    """Mechanical cost of transport over a segment's settled span."""

    abs: float | None = doc("∫Σ|τ q̇| dt / (m g d); null below 5 cm of travel")
    positive: float | None = doc("the same with positive work only")
    distance_m: float = doc("distance over the surface")
    energy_J: float = doc("∫Σ|τ q̇| dt")


@dataclass(frozen=True)
class StanceStats:
    """Stance durations of one leg in a segment, s (null with too few stances)."""

    mean: float | None = doc("mean stance time")
    std: float | None = doc("its standard deviation")


@dataclass(frozen=True)
class RunStanceStats:
    """Stance durations of one leg over the whole run, s."""

    mean: float | None = doc("mean stance time")
    std: float | None = doc("its standard deviation")
    cv: float | None = doc("coefficient of variation, std / mean")


@dataclass(frozen=True)
class SegmentCommand:
    vx_mps: float = doc("commanded forward speed over the world")
    vy_mps: float = doc("commanded leftward speed")
    yaw_rate_rps: float = doc("commanded yaw rate")


@dataclass(frozen=True)
class Segment:
    """One span of constant command and belt speeds; metrics use ``[settled_s, end_s]``."""

    index: int = doc("position in time order, from 0")
    start_s: float = doc("start of the span")
    end_s: float = doc("end of the span")
    settled_s: float = doc("start of the measured part (1 s after the command's ramp)")
    command: SegmentCommand = doc("the command")
    belts: dict[str, float] = doc("belt speeds by belt name (positive: surface moving to -x)")
    walking_speed_mps: float = doc("commanded vx plus belt speed: the speed asked over the surface")
    gait: str = doc(
        "most common stride class: stand, lateral-sequence walk, diagonal-sequence walk, "
        "three-beat, trot, pace, bound, pronk, irregular; hexapods tripod, tetrapod, ripple, "
        "wave (fistool/analysis/gait.py)"
    )
    gait_counts: dict[str, int] = doc("strides per class")
    strides: int = doc("strides in the span")
    beats: int = doc("median beats (footfalls) per stride")
    duty_factor: dict[str, float | None] = doc("mean duty factor per leg")
    limb_phase: dict[str, float | None] = doc(
        "circular mean limb phase per leg relative to LH, [0, 1); null for a leg that did not step"
    )
    footfall_order: str = doc("most common footfall order, e.g. `LH LF RH RF`")
    speed_mps: float | None = doc("measured mean speed over the surface")
    stance_s: dict[str, StanceStats] = doc("stance durations per leg")
    cot: CostOfTransport = doc("cost of transport")
    attitude: Attitude = doc("attitude over the settled span")


@dataclass(frozen=True)
class Recovery:
    """One disturbance and how the robot came back from it (``fistool/analysis/recovery.py``)."""

    kind: str = doc("push, belt start, belt stop or belt change")
    t_s: float = doc("when it began")
    effective_s: float = doc("when it had fully acted: a push's end, a belt ramp's end")
    description: str = doc("one line for reports")
    peak_velocity_error_mps: float | None = doc(
        "peak |horizontal base velocity - command| (world) in the 5 s window"
    )
    band_mps: float | None = doc(
        "recovery band: max(0.15 m/s, 1.5 x the 95th percentile of the stride-averaged error "
        "in the 2 s before)"
    )
    time_s: float | None = doc(
        "time from t_s until the error averaged over a centred 0.5 s window is inside the band "
        "and |roll|, |pitch| < 0.1 rad hold for 0.5 s, searched from effective_s or the "
        "averaged error's later peak; null if never"
    )
    recovered: bool = doc("time_s is not null")
    steps: int = doc("touchdowns until recovered (or over the window)")
    peak_roll_rad: float | None = doc("largest |roll| in the window")
    peak_pitch_rad: float | None = doc("largest |pitch| in the window")
    capture_point_excursion_m: float | None = doc(
        "largest distance of p + v sqrt(z/g) from the centroid of the feet in contact"
    )
    fell: bool = doc("the fall (if any) happened in the window")


@dataclass(frozen=True)
class Damaged:
    """A part of the log that failed its CRC or framing checks and was skipped."""

    start_s: float | None = doc("start of the simulated span lost (null: unbounded)")
    end_s: float | None = doc("its end (both null: only metadata was damaged)")
    reason: str = doc("what failed")


@dataclass(frozen=True)
class Summary:
    """``summary.json``: one analysed run."""

    schema: str = doc(f'"{SCHEMA}"')
    log: str = doc("the log file analysed")
    scenario: str | None = doc("scenario name")
    robot: str | None = doc("robot name")
    controller: str | None = doc("controller kind")
    seed: int | None = doc("random seed of the run")
    unfinished: bool = doc("the log had no MCAP footer (killed run); analysed to its last flush")
    damaged: list[Damaged] = doc("parts of the log that were skipped")
    span_s: list[float] = doc("analysed time span [start, end] (after --start/--end)")
    duration_s: float = doc("simulated time the run reached")
    fell: bool = doc("the robot fell")
    fall_time_s: float | None = doc("when it fell")
    fall_reason: str = doc("why (a body touching the ground, base too low)")
    distance_m: float | None = doc("distance over the surface under the robot, whole run")
    mean_speed_mps: float | None = doc("mean speed over that surface, whole run")
    attitude: Attitude = doc("attitude after the first second")
    steps: dict[str, int] = doc(
        "touchdowns per leg (debounced: gaps < 30 ms merged, stances < 30 ms dropped; the "
        "stance the run starts in is not a step)"
    )
    steps_by_surface: dict[str, dict[str, int]] = doc(
        "touchdowns per leg and surface (ground, belt or board name)"
    )
    stance_s: dict[str, RunStanceStats] = doc("stance durations per leg over the run")
    segments: list[Segment] = doc("command segments in time order")
    recoveries: list[Recovery] = doc("one per disturbance: push, belt start, stop or change")
    warnings: list[str] = doc("e.g. an unfinished log")
    notes: list[str] = doc("what the run told the user about its parameters")


# --- building, schema, paths -------------------------------------------------------------


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _optional(tp: Any) -> tuple[Any, bool]:
    """``(T, True)`` for ``T | None``, else ``(tp, False)``."""
    if typing.get_origin(tp) in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return args[0], True
    return tp, False


def build(cls: type, data: Any, path: str = "summary") -> Any:
    """``data`` (JSON-like) as an instance of dataclass ``cls``, recursively.

    Raises:
        ValueError: a field is missing, undeclared or of the wrong type (named by its path).
    """
    return _build(cls, data, path)


def _build(tp: Any, value: Any, path: str) -> Any:
    tp, nullable = _optional(tp)
    if value is None:
        if nullable:
            return None
        raise ValueError(f"{path}: null where {_name(tp)} is declared")
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ValueError(f"{path}: expected a table, got {type(value).__name__}")
        hints = _hints(tp)  # type: ignore[arg-type]
        missing = [k for k in hints if k not in value]
        extra = [k for k in value if k not in hints]
        if missing or extra:
            raise ValueError(
                f"{path}: "
                + "; ".join(
                    ([f"missing {', '.join(missing)}"] if missing else [])
                    + ([f"undeclared {', '.join(map(str, extra))}"] if extra else [])
                )
            )
        return tp(**{k: _build(h, value[k], f"{path}.{k}") for k, h in hints.items()})  # type: ignore[operator]
    if origin is list:
        (item,) = typing.get_args(tp)
        if not isinstance(value, list | tuple):
            raise ValueError(f"{path}: expected a list, got {type(value).__name__}")
        return [_build(item, v, f"{path}.{i}") for i, v in enumerate(value)]
    if origin is dict:
        _, item = typing.get_args(tp)
        if not isinstance(value, dict):
            raise ValueError(f"{path}: expected a table, got {type(value).__name__}")
        return {str(k): _build(item, v, f"{path}.{k}") for k, v in value.items()}
    ok = {
        str: isinstance(value, str),
        bool: isinstance(value, bool),
        int: isinstance(value, int) and not isinstance(value, bool),
        float: isinstance(value, int | float) and not isinstance(value, bool),
    }.get(tp)
    if ok is None:
        raise ValueError(f"{path}: no rule for declared type {tp!r}")
    if not ok:
        raise ValueError(f"{path}: expected {_name(tp)}, got {value!r}")
    return float(value) if tp is float else value


def _name(tp: Any) -> str:
    return {str: "a string", bool: "true/false", int: "an integer", float: "a number"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def to_json(record: Any) -> Any:
    """A built record as plain JSON-ready values (the inverse of :func:`build`)."""
    return dataclasses.asdict(record)


def json_schema(cls: type = Summary) -> dict[str, Any]:
    """JSON schema (draft 2020-12) of ``cls``'s records."""

    def of(tp: Any, description: str = "") -> dict[str, Any]:
        tp, nullable = _optional(tp)
        origin = typing.get_origin(tp)
        if dataclasses.is_dataclass(tp):
            out: dict[str, Any] = {
                "type": "object",
                "properties": {
                    f.name: of(_hints(tp)[f.name], f.metadata.get("doc", ""))  # type: ignore[arg-type]
                    for f in dataclasses.fields(tp)
                },
                "required": [f.name for f in dataclasses.fields(tp)],
                "additionalProperties": False,
            }
        elif origin is list:
            out = {"type": "array", "items": of(typing.get_args(tp)[0])}
        elif origin is dict:
            out = {"type": "object", "additionalProperties": of(typing.get_args(tp)[1])}
        else:
            out = {"type": {str: "string", bool: "boolean", int: "integer", float: "number"}[tp]}
        if nullable:
            out = {"anyOf": [out, {"type": "null"}]}
        if description:
            out["description"] = description
        return out

    schema = of(cls)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = SCHEMA
    return schema


def _type_text(tp: Any) -> str:
    tp, nullable = _optional(tp)
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        s = "table"
    elif origin is list:
        s = f"list of {_type_text(typing.get_args(tp)[0])}"
    elif origin is dict:
        s = f"table of {_type_text(typing.get_args(tp)[1])}"
    else:
        s = {str: "string", bool: "bool", int: "integer", float: "number"}[tp]
    return s + ("\\|null" if nullable else "")


def markdown(cls: type = Summary) -> str:
    """The fields of ``cls`` as a table, one row per leaf path (``N``: a list index, ``<LEG>``
    and the like: a table key)."""
    rows = ["| path | type | meaning |", "| --- | --- | --- |"]
    keys = {"steps": "<LEG>", "steps_by_surface": "<LEG>", "stance_s": "<LEG>"}

    def walk(tp: Any, prefix: str) -> None:
        for f in dataclasses.fields(tp):
            h = _hints(tp)[f.name]
            path = f"{prefix}{f.name}"
            rows.append(f"| `{path}` | {_type_text(h)} | {f.metadata.get('doc', '')} |")
            inner, _ = _optional(h)
            origin = typing.get_origin(inner)
            if dataclasses.is_dataclass(inner):
                walk(inner, f"{path}.")
            elif origin in (list, dict):
                item = typing.get_args(inner)[-1]
                if dataclasses.is_dataclass(item):
                    key = "N" if origin is list else keys.get(f.name, "<KEY>")
                    walk(item, f"{path}.{key}.")

    walk(cls, "")
    return "\n".join(rows)


def path_problem(path: str, cls: type = Summary) -> str | None:
    """Why ``path`` (dotted, list items by index) can never exist in a record of ``cls``, or
    None if it can (a table key or list index may still be absent from a given run)."""
    tp: Any = cls
    done: list[str] = []
    for part in path.split("."):
        tp, _ = _optional(tp)
        origin = typing.get_origin(tp)
        where = ".".join(done) or "the summary"
        if dataclasses.is_dataclass(tp):
            hints = _hints(tp)  # type: ignore[arg-type]
            if part not in hints:
                near = difflib.get_close_matches(part, list(hints), n=3)
                hint = f"; did you mean {' or '.join(near)}?" if near else ""
                return f"{where} has no field {part!r} (fields: {', '.join(hints)}){hint}"
            tp = hints[part]
        elif origin is list:
            if not part.lstrip("-").isdigit():
                return f"{where} is a list: give an item number, not {part!r}"
            tp = typing.get_args(tp)[0]
        elif origin is dict:
            tp = typing.get_args(tp)[1]
        else:
            return f"{where} is a {_type_text(tp)}, it has no {part!r}"
        done.append(part)
    return None


def schema_document() -> str:
    """``docs/summary-schema.md``."""
    return (
        f"# `summary.json` (schema `{SCHEMA}`)\n\n"
        "Written by `fistool analyze log` into the report folder; `fistool report` checks a "
        "suite's expectations against it (`PATH OP VALUE`, dotted paths, list items by index), "
        "and refuses, before anything runs, a path no summary can hold. Generated from the "
        "records in `fistool/analysis/summary.py` (`python -m fistool.analysis.summary > "
        "docs/summary-schema.md`; a test keeps it current); the JSON schema is "
        "`fistool.analysis.summary.json_schema()`, and every summary the analysis writes "
        "validates against it. Times in s, speeds in m/s, angles in rad, lengths in m; `null` "
        "where a value is undefined.\n\n" + markdown() + "\n"
    )


if __name__ == "__main__":
    print(schema_document(), end="")
