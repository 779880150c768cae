"""MCAP log reader: every record of a fistool log, from finished and unfinished files alike.

Reads the file as a stream (no seeking, no summary section needed), so a log cut short by a
crash or a kill gives everything up to its last complete chunk, and says it was unfinished.
"""

from __future__ import annotations

import gc
import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import orjson
from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, DataEnd, Footer, Header, Message, Metadata
from mcap.stream_reader import StreamReader

from fistool.errors import LogFormatError
from fistool.log.schema import META_NAME, MJCF_ATTACHMENT, PROFILE, SUMMARY_NAME

MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass
class LogData:
    """A log's contents.

    Attributes:
        path: the file.
        meta: the run's provenance (scenario text, parameters, robot, versions, seed, ...).
        summary: the run's outcome, or None if the run never finished.
        mjcf: the simulated model, as MJCF text.
        messages: per topic, ``(log_time_ns, decoded message)`` in file order.
        unfinished: the file ends without MCAP's footer (killed run or still being written).
    """

    path: str
    meta: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, Any] | None = None
    mjcf: str | None = None
    messages: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)
    unfinished: bool = False


def _decode_meta(md: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in md.items():
        try:
            out[k] = json.loads(v)
        except (json.JSONDecodeError, TypeError):
            out[k] = v
    return out


def iter_records(path: Path) -> Iterator[Any]:
    """Records of an MCAP file in file order; stops quietly where a truncated file ends."""
    with open(path, "rb") as f:
        reader = StreamReader(f, skip_magic=False, validate_crcs=False)
        try:
            yield from reader.records
        except (McapError, EOFError, ValueError, OSError, Exception) as err:  # noqa: BLE001
            # Truncated chunk or record: everything before it has been yielded.
            if isinstance(err, MemoryError | KeyboardInterrupt):
                raise
            return


@contextmanager
def no_gc() -> Iterator[None]:
    """Pause the cyclic garbage collector: decoding a log creates millions of small objects and
    nothing cyclic, and collections triggered by them doubled the decode time."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.freeze()  # what was decoded holds no cycles: keep it out of later collections
            gc.enable()


def read_log(path: str | Path, topics: tuple[str, ...] | None = None) -> LogData:
    """Read a fistool log (``topics``: only these channels' messages).

    Raises:
        LogFormatError: missing file, not MCAP, or an MCAP file fistool did not write.
    """
    with no_gc():
        return _read_log(path, topics)


def _read_log(path: str | Path, topics: tuple[str, ...] | None = None) -> LogData:
    p = Path(path)
    if not p.exists():
        raise LogFormatError(str(p), "no such file")
    if p.is_dir():
        raise LogFormatError(str(p), "is a folder; give an .mcap log file")
    with open(p, "rb") as f:
        magic = f.read(len(MCAP_MAGIC))
        f.seek(0, 2)
        size = f.tell()
        f.seek(max(size - len(MCAP_MAGIC), 0))
        finished = f.read(len(MCAP_MAGIC)) == MCAP_MAGIC and size > 2 * len(MCAP_MAGIC)
    if magic != MCAP_MAGIC:
        raise LogFormatError(str(p), "not an MCAP file (no MCAP magic at its start)")
    if finished:
        try:
            return _read_indexed(p, topics)
        except (McapError, ValueError, KeyError, OSError):
            pass  # damaged summary section: read it as a stream
    return _read_stream(p, topics)


def _read_indexed(p: Path, topics: tuple[str, ...] | None) -> LogData:
    """A finished file through its index (twice as fast as parsing every record)."""
    from mcap.reader import make_reader

    out = LogData(str(p))
    loads = orjson.loads
    with open(p, "rb") as f:
        reader = make_reader(f)
        if reader.get_header().profile != PROFILE:
            raise LogFormatError(
                str(p), "an MCAP file, but not a fistool log (its profile is not 'fistool')"
            )
        for md in reader.iter_metadata():
            if md.name == META_NAME:
                out.meta = _decode_meta(md.metadata)
            elif md.name == SUMMARY_NAME:
                out.summary = _decode_meta(md.metadata).get("summary")
        for att in reader.iter_attachments():
            if att.name == MJCF_ATTACHMENT:
                out.mjcf = att.data.decode()
        for _, ch, msg in reader.iter_messages(
            topics=list(topics) if topics else None, log_time_order=False
        ):
            out.messages.setdefault(ch.topic, []).append((msg.log_time, loads(msg.data)))
    for v in out.messages.values():
        v.sort(key=lambda tm: tm[0])
    return out


def _read_stream(p: Path, topics: tuple[str, ...] | None) -> LogData:
    """Any file, finished or not, record by record."""
    out = LogData(str(p))
    channels: dict[int, str] = {}
    ended = False
    ours = False
    loads = orjson.loads
    for rec in iter_records(p):
        if type(rec) is Message:  # the common case first
            topic = channels.get(rec.channel_id, "")
            if topics is None or topic in topics:
                out.messages.setdefault(topic, []).append((rec.log_time, loads(rec.data)))
        elif isinstance(rec, Header):
            ours = rec.profile == PROFILE
        elif isinstance(rec, Channel):
            channels[rec.id] = rec.topic
        elif isinstance(rec, Metadata):
            if rec.name == META_NAME:
                out.meta = _decode_meta(rec.metadata)
            elif rec.name == SUMMARY_NAME:
                out.summary = _decode_meta(rec.metadata).get("summary")
        elif isinstance(rec, Attachment) and rec.name == MJCF_ATTACHMENT:
            out.mjcf = rec.data.decode()
        elif isinstance(rec, DataEnd | Footer):
            ended = True
    if not ours:
        raise LogFormatError(
            str(p), "an MCAP file, but not a fistool log (its profile is not 'fistool')"
        )
    out.unfinished = not ended
    return out
