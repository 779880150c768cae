"""Logs as pandas DataFrames: one per channel, one row per message, columns by field path.

Nested fields become dotted column names (``base.pos.x``, ``foot.LF.x_hip``), list items their
index (``joint.q.3``); the index is simulated time in seconds. A channel with a record layout
(``/state``) is decoded in one gather over all its messages (:func:`fistool.log.encoding.
decode_payloads`), its columns exactly the layout's; a labelled field's column holds the labels.
JSON channels are flattened by a function built from the first message's shape.
"""

from __future__ import annotations

import operator
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fistool.errors import DamagedLogWarning, LogFormatError, UnfinishedLogWarning
from fistool.log.encoding import decode_payloads
from fistool.log.reader import DamagedSpan, LogData, no_gc, read_log
from fistool.records import RecordLayout


@dataclass
class LogFrames:
    """A log's channels as DataFrames, with its metadata.

    Attributes:
        frames: per topic, a DataFrame indexed by time (s), columns by field path.
        meta, summary, mjcf, unfinished, damaged: as in :class:`fistool.log.reader.LogData`.
    """

    path: str
    frames: dict[str, pd.DataFrame]
    meta: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, Any] | None = None
    mjcf: str | None = None
    unfinished: bool = False
    damaged: list[DamagedSpan] = field(default_factory=list)

    @property
    def state(self) -> pd.DataFrame:
        """The ``/state`` channel (one row per control tick)."""
        return self.frames.get("/state", pd.DataFrame())


def field_paths(msg: Any, prefix: str = "") -> list[tuple[str, tuple[Any, ...]]]:
    """``(column name, key path)`` for every leaf of a message (dict keys, list indices)."""
    out: list[tuple[str, tuple[Any, ...]]] = []
    if isinstance(msg, dict):
        for k, v in msg.items():
            name = f"{prefix}.{k}" if prefix else str(k)
            out += [(n, (k, *a)) for n, a in field_paths(v, name)]
    elif isinstance(msg, list):
        for i, v in enumerate(msg):
            name = f"{prefix}.{i}" if prefix else str(i)
            out += [(n, (i, *a)) for n, a in field_paths(v, name)]
    else:
        out.append((prefix, ()))
    return out


def _leaf(msg: Any, keys: tuple[Any, ...]) -> Any:
    for k in keys:
        msg = msg[k]
    return msg


def _getter(paths: list[tuple[Any, ...]]) -> Callable[[Any], tuple[Any, ...]]:
    """One function giving the leaves at ``paths`` of a message, as a tuple in that order.

    Built from :func:`operator.itemgetter` over the message's key tree (no code is generated
    from the log's keys): a node's leaf children come from one C-level ``itemgetter`` call.
    """
    if paths == [()]:
        return lambda m: (m,)
    tree: dict[Any, list[tuple[Any, ...]]] = {}
    for p in paths:
        tree.setdefault(p[0], []).append(p[1:])
    # Paths come from a depth-first walk, so those sharing a first key are contiguous and
    # grouping by it keeps their order.
    leaves = [k for k, rest in tree.items() if rest == [()]]
    if len(leaves) == len(tree):
        g = operator.itemgetter(*leaves)
        return (lambda m: (g(m),)) if len(leaves) == 1 else g
    parts = [(k, None if rest == [()] else _getter(rest)) for k, rest in tree.items()]

    def get(m: Any) -> tuple[Any, ...]:
        out: tuple[Any, ...] = ()
        for k, f in parts:
            out += (m[k],) if f is None else f(m[k])
        return out

    return get


def _flattener(first: Any) -> tuple[list[str], Any, list[str], Any]:
    """Accessors for the numeric leaves and for the others (strings)."""
    paths = field_paths(first)
    numeric = (int, float, bool, type(None))  # null is a NaN number (orjson writes NaN as null)
    num = [(n, a) for n, a in paths if _leaf(first, a).__class__ in numeric]
    other = [(n, a) for n, a in paths if _leaf(first, a).__class__ not in numeric]
    num_fn = _getter([a for _, a in num]) if num else (lambda m: ())
    other_fn = _getter([a for _, a in other]) if other else (lambda m: ())
    return [n for n, _ in num], num_fn, [n for n, _ in other], other_fn


def to_frame(messages: list[tuple[int, Any]]) -> pd.DataFrame:
    """One channel's ``(log_time_ns, message)`` list as a DataFrame indexed by time in s."""
    if not messages:
        return pd.DataFrame()
    num_names, num_fn, other_names, other_fn = _flattener(messages[0][1])
    times = np.fromiter((t for t, _ in messages), dtype=np.int64, count=len(messages))
    try:
        nums = np.array([num_fn(m) for _, m in messages], dtype=float)
        others = [other_fn(m) for _, m in messages] if other_names else []
    except (KeyError, IndexError, TypeError):
        # Messages of different shapes (e.g. a controller that logs more later): slow path.
        df = pd.json_normalize([m for _, m in messages], sep=".")
        df.index = pd.Index(times / 1e9, name="t")
        return df
    df = pd.DataFrame(nums, columns=num_names)
    if other_names:
        odf = pd.DataFrame.from_records(others, columns=other_names)
        df = pd.concat([df, odf], axis=1)[[*num_names, *other_names]]
    df.index = pd.Index(times / 1e9, name="t")
    return df


def layout_frame(layout: RecordLayout, messages: list[tuple[int, bytes]]) -> pd.DataFrame:
    """One layout channel's ``(log_time_ns, bytes)`` list as a DataFrame indexed by time in s."""
    times = np.fromiter((t for t, _ in messages), dtype=np.int64, count=len(messages))
    vals = decode_payloads(layout, [m for _, m in messages])
    df = pd.DataFrame(vals, columns=layout.columns)
    for f in layout.fields:
        if f.labels:
            names = np.array(f.labels, dtype=object)
            for c in f.columns:
                df[c] = names[df[c].to_numpy().astype(int)]
    df.index = pd.Index(times / 1e9, name="t")
    return df


def load_frames(
    path: str | Path,
    start_s: float | None = None,
    end_s: float | None = None,
    topics: tuple[str, ...] | None = None,
) -> LogFrames:
    """Read a log into DataFrames, optionally only ``start_s <= t <= end_s`` and ``topics``.

    Warns with :class:`UnfinishedLogWarning` when the log was not finished.

    Raises:
        LogFormatError: not a file, not MCAP, not a fistool log.
    """
    data: LogData = read_log(path, topics)
    for span in data.damaged:
        warnings.warn(f"{path}: damaged log: {span.describe()}", DamagedLogWarning, stacklevel=2)
    if data.unfinished:
        warnings.warn(
            f"{path}: the log is unfinished (the run was killed or is still going); "
            "read up to its last flush",
            UnfinishedLogWarning,
            stacklevel=2,
        )
    frames = {}
    lo = -np.inf if start_s is None else start_s * 1e9
    hi = np.inf if end_s is None else end_s * 1e9
    for topic, msgs in data.messages.items():
        if start_s is not None or end_s is not None:
            msgs = [(t, m) for t, m in msgs if lo <= t <= hi]
        with no_gc():
            if topic in data.layouts:
                try:
                    frames[topic] = layout_frame(data.layouts[topic], msgs)
                except ValueError as err:
                    raise LogFormatError(
                        str(path), f"its {topic} messages do not match their layout ({err})"
                    ) from err
            elif msgs and isinstance(msgs[0][1], bytes):
                warnings.warn(
                    f"{path}: channel {topic} is binary with no record layout; left out",
                    DamagedLogWarning,
                    stacklevel=2,
                )
            else:
                frames[topic] = to_frame(msgs)
    return LogFrames(
        str(path), frames, data.meta, data.summary, data.mjcf, data.unfinished, data.damaged
    )
