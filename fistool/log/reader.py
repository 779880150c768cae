"""MCAP log reader: every intact record of a fistool log, with what was damaged or cut off.

One pass over the file's records in file order (no seeking, no summary section needed), so a log
cut short by a crash or a kill gives everything up to its last complete chunk and says it was
unfinished. Every check the format offers is made, and a failed one is reported, never read as
data:

- each chunk's CRC (a chunk whose bytes changed, or that does not decompress, is skipped, and
  the simulated time span it held is reported as lost);
- the record framing (a damaged length or opcode: reading resumes at the next intact chunk or
  metadata record, and the span in between is reported as lost);
- the attachment's CRC (the MJCF model), and the data section's CRC over everything else
  (metadata, header), which fistool's writer records.

The record parsing is mcap's own (:mod:`mcap.records`, :func:`mcap.stream_reader.breakup_chunk`);
this module only frames records (opcode, 8-byte length) so that it can step over damage.
"""

from __future__ import annotations

import gc
import io
import json
import mmap
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import orjson
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, DataEnd, Footer, Header, Message, Metadata
from mcap.stream_reader import breakup_chunk

from fistool.errors import LogFormatError
from fistool.log.encoding import decode_payloads
from fistool.log.schema import LAYOUT_KEY, META_NAME, MJCF_ATTACHMENT, PROFILE, SUMMARY_NAME
from fistool.records import RecordLayout

MCAP_MAGIC = b"\x89MCAP0\r\n"
_FRAME = 9  # opcode (1 byte) + record length (8 bytes, little-endian)
_RESYNC_OPS = (Opcode.CHUNK, Opcode.METADATA, Opcode.ATTACHMENT, Opcode.DATA_END)


@dataclass(frozen=True)
class DamagedSpan:
    """Part of a log that could not be read as written.

    Attributes:
        start_s, end_s: the simulated time span whose messages were lost, s (None: not bounded
            by an intact chunk on that side; both None: no messages were lost, other records
            were damaged).
        reason: what failed (``chunk CRC mismatch``, ``record framing``, ...).
    """

    start_s: float | None
    end_s: float | None
    reason: str

    def describe(self) -> str:
        if self.start_s is None and self.end_s is None:
            return self.reason
        lo = "the start" if self.start_s is None else f"{self.start_s:.3f} s"
        hi = "the end" if self.end_s is None else f"{self.end_s:.3f} s"
        return f"messages from {lo} to {hi} lost ({self.reason})"

    def as_dict(self) -> dict[str, Any]:
        return {"start_s": self.start_s, "end_s": self.end_s, "reason": self.reason}


@dataclass
class LogData:
    """A log's contents.

    Attributes:
        path: the file.
        meta: the run's provenance (scenario text, parameters, robot, versions, seed, ...).
        summary: the run's outcome, or None if the run never finished.
        mjcf: the simulated model, as MJCF text.
        messages: per topic, ``(log_time_ns, message)`` in time order: decoded JSON, or for a
            channel with a record layout (``/state``) the message's bytes (decode them all at
            once with :meth:`values`, or one by one with :meth:`records`).
        layouts: the record layout of each such channel.
        unfinished: the run never finished: the file ends without MCAP's footer (a killed run,
            or one still being written), or it has no run summary (a run that died, its file
            closed as it stood).
        damaged: what could not be read as written (empty for an intact log).
    """

    path: str
    meta: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, Any] | None = None
    mjcf: str | None = None
    messages: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)
    unfinished: bool = False
    damaged: list[DamagedSpan] = field(default_factory=list)
    layouts: dict[str, RecordLayout] = field(default_factory=dict)

    def values(self, topic: str) -> Any:
        """``(N, size)`` float array of a layout channel's messages, in :attr:`messages` order."""
        return decode_payloads(self.layouts[topic], [m for _, m in self.messages.get(topic, [])])

    def records(self, topic: str) -> list[tuple[int, dict[str, Any]]]:
        """A channel's messages as ``(log_time_ns, nested dict)`` (JSON ones as they are)."""
        if topic not in self.layouts:
            return list(self.messages.get(topic, []))
        layout = self.layouts[topic]
        times = [t for t, _ in self.messages.get(topic, [])]
        return [(t, layout.unflatten(v)) for t, v in zip(times, self.values(topic), strict=True)]


def _decode_meta(md: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in md.items():
        try:
            out[k] = json.loads(v)
        except (json.JSONDecodeError, TypeError, RecursionError):
            out[k] = v
    return out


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

    Damage is reported in :attr:`LogData.damaged`, not raised: what is intact is still read.

    Raises:
        LogFormatError: missing file, not a regular file, not MCAP, or not a fistool log.
    """
    p = Path(path)
    if not p.exists():
        raise LogFormatError(str(p), "no such file")
    if p.is_dir():
        raise LogFormatError(str(p), "is a folder; give an .mcap log file")
    if not p.is_file():
        raise LogFormatError(str(p), "not a regular file (a device or a pipe); give an .mcap log")
    try:
        with open(p, "rb") as f:
            if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise LogFormatError(str(p), "not an MCAP file (no MCAP magic at its start)")
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf, no_gc():
                return _Walk(str(p), buf, topics).read()
    except OSError as err:
        raise LogFormatError(str(p), f"cannot read ({err.strerror or err})") from err


# The records fistool reads, by opcode (mcap's parsers; a message's needs its length).
_PARSERS: dict[int, Any] = {
    Opcode.CHUNK: Chunk.read,
    Opcode.METADATA: Metadata.read,
    Opcode.ATTACHMENT: Attachment.read,
    Opcode.HEADER: Header.read,
    Opcode.DATA_END: DataEnd.read,
    Opcode.FOOTER: Footer.read,
    Opcode.CHANNEL: Channel.read,
}


def _parse(op: int, body: bytes) -> Any:
    """The record of opcode ``op`` whose content is exactly ``body``; None for a record fistool
    does not read (indexes, statistics, schemas)."""
    stream = ReadDataStream(io.BytesIO(body))
    if op == Opcode.MESSAGE:
        rec = Message.read(stream, len(body))
    elif op in _PARSERS:
        rec = _PARSERS[op](stream)
    else:
        return None
    if stream.count != len(body):
        raise ValueError("record content does not fill its length")
    return rec


class _Walk:
    """One pass over an MCAP file's records, collecting a :class:`LogData`."""

    def __init__(self, path: str, buf: mmap.mmap, topics: tuple[str, ...] | None) -> None:
        self.buf = buf
        self.n = len(buf)
        self.topics = topics
        self.out = LogData(path)
        self.channels: dict[int, str] = {}
        self.binary: set[int] = set()  # channels whose messages stay bytes (record layouts)
        self.profile: str | None = None
        self.last_end_ns: int | None = None  # time of the last message of an intact chunk
        self.pending: str | None = None  # damage waiting for the next intact chunk's start
        self.orphans: list[tuple[int, int, bytes]] = []  # messages of channels not yet defined

    def read(self) -> LogData:
        out, buf = self.out, self.buf
        pos = len(MCAP_MAGIC)
        data_end: tuple[int, DataEnd] | None = None
        finished = False
        while pos + _FRAME <= self.n:
            op = buf[pos]
            length = int.from_bytes(buf[pos + 1 : pos + _FRAME], "little")
            end = pos + _FRAME + length
            rec: Any = None
            body = b""
            ok = end <= self.n
            if ok:
                body = buf[pos + _FRAME : end]
                try:
                    rec = _parse(op, body)
                except Exception:  # noqa: BLE001 - any parse failure is damage, reported below
                    ok = False
            if not ok:
                if data_end is not None:
                    break  # the summary section (indexes) is not needed: every message is read
                nxt = self._resync(pos + 1)
                if nxt is None:
                    # Nothing intact follows: a file cut inside its last record (a kill), or
                    # damage in the final records of a finished one (its last magic says which).
                    if self._ends_with_magic():
                        self._damage("record framing")
                    break
                self._damage("record framing")
                pos = nxt
                continue
            pos = end
            if isinstance(rec, Chunk):
                self._chunk(rec)
            elif isinstance(rec, Header):
                self.profile = rec.profile
                if rec.profile != PROFILE:
                    break
            elif isinstance(rec, Metadata):
                if rec.name == META_NAME:
                    out.meta = _decode_meta(rec.metadata)
                    self.profile = self.profile or PROFILE  # a damaged header: still ours
                elif rec.name == SUMMARY_NAME:
                    out.summary = _decode_meta(rec.metadata).get("summary")
            elif isinstance(rec, Attachment) and rec.name == MJCF_ATTACHMENT:
                self._attachment(rec, body)
            elif isinstance(rec, Channel):
                if rec.id not in self.channels:  # summary section: a lost definition
                    self._channel(rec)
            elif isinstance(rec, DataEnd):
                data_end = (pos - _FRAME - length, rec)
            elif isinstance(rec, Footer):
                finished = True
                break
        if self.profile != PROFILE:
            raise LogFormatError(
                out.path, "an MCAP file, but not a fistool log (its profile is not 'fistool')"
            )
        if self.pending is not None:
            self._lost(self.last_end_ns, None, self.pending)
        if data_end is not None:
            at, rec = data_end
            crc = rec.data_section_crc
            if crc and zlib.crc32(buf[:at]) != crc and not out.damaged:
                self._lost(None, None, _OUTSIDE_CHUNKS)
            finished = finished or self._ends_with_magic()
        lost = 0
        for channel_id, t, raw in self.orphans:
            topic = self.channels.get(channel_id)
            if topic is None:
                lost += 1
            elif self.topics is None or topic in self.topics:
                msg = raw if channel_id in self.binary else orjson.loads(raw)
                out.messages.setdefault(topic, []).append((t, msg))
        if lost:
            self._lost(None, None, f"{lost} messages of a channel whose definition was lost")
        # A run writes its summary last; a file closed without one is a run that died (its
        # writer closed the file as it stood), as unfinished as a killed run's.
        out.unfinished = not finished or out.summary is None
        for msgs in out.messages.values():
            msgs.sort(key=lambda tm: tm[0])
        return out

    def _ends_with_magic(self) -> bool:
        k = len(MCAP_MAGIC)
        return self.n >= 2 * k and self.buf[self.n - k : self.n] == MCAP_MAGIC

    def _resync(self, start: int) -> int | None:
        """The offset of the next intact record (chunk, metadata, attachment, data end)."""
        buf, n = self.buf, self.n
        found = {op: buf.find(bytes([op]), start) for op in _RESYNC_OPS}
        while True:
            live = [k for k in found.values() if k != -1]
            if not live:
                return None
            at = min(live)
            op = buf[at]
            found[op] = buf.find(bytes([op]), at + 1)
            if at + _FRAME > n:
                continue
            length = int.from_bytes(buf[at + 1 : at + _FRAME], "little")
            end = at + _FRAME + length
            if end > n:
                continue
            body = buf[at + _FRAME : end]
            try:
                rec = _parse(op, body)
            except Exception:  # noqa: BLE001, S112 - not a record boundary; keep looking
                continue
            if _intact(rec, body):
                return at

    def _chunk(self, chunk: Chunk) -> None:
        try:
            records = breakup_chunk(chunk, validate_crc=True)
        except Exception as err:  # noqa: BLE001 - CRC mismatch, bad compression, bad records
            crc = "crc" in str(err).lower()
            self._damage("chunk CRC mismatch" if crc else "chunk does not decompress or parse")
            return
        loads = orjson.loads
        decoded: list[tuple[str, int, Any]] = []
        first_ns: int | None = None
        last_ns: int | None = None
        try:
            for rec in records:
                if type(rec) is Message:
                    t = rec.log_time
                    if first_ns is None:
                        first_ns = t
                    last_ns = t
                    topic = self.channels.get(rec.channel_id)
                    if topic is None:  # defined in a damaged chunk: the summary section may say
                        self.orphans.append((rec.channel_id, t, rec.data))
                    elif self.topics is None or topic in self.topics:
                        raw = rec.data
                        msg = raw if rec.channel_id in self.binary else loads(raw)
                        decoded.append((topic, t, msg))
                elif isinstance(rec, Channel):
                    self._channel(rec)
        except orjson.JSONDecodeError:
            self._damage("message not JSON")
            return
        if self.pending is not None and first_ns is not None:
            self._lost(self.last_end_ns, first_ns, self.pending)
            self.pending = None
        messages = self.out.messages
        for topic, t, msg in decoded:
            messages.setdefault(topic, []).append((t, msg))
        if last_ns is not None:
            self.last_end_ns = last_ns

    def _channel(self, ch: Channel) -> None:
        self.channels[ch.id] = ch.topic
        if ch.message_encoding != "json":
            self.binary.add(ch.id)
        layout = ch.metadata.get(LAYOUT_KEY)
        if layout is None:
            return
        try:
            self.out.layouts[ch.topic] = RecordLayout.from_json(json.loads(layout))
        except (ValueError, TypeError, KeyError):
            self._lost(None, None, f"channel {ch.topic}'s record layout is damaged")

    def _attachment(self, att: Attachment, body: bytes) -> None:
        if not _intact(att, body):
            self._lost(None, None, "the MJCF model attachment is damaged (CRC mismatch)")
            return
        try:
            self.out.mjcf = att.data.decode()
        except UnicodeDecodeError:
            self._lost(None, None, "the MJCF model attachment is not UTF-8 text")

    def _damage(self, reason: str) -> None:
        """Damage between the last intact chunk and the next one (whose start closes it)."""
        if self.pending is None:
            self.pending = reason

    def _lost(self, start_ns: int | None, end_ns: int | None, reason: str) -> None:
        self.out.damaged.append(
            DamagedSpan(
                None if start_ns is None else start_ns / 1e9,
                None if end_ns is None else end_ns / 1e9,
                reason,
            )
        )


_OUTSIDE_CHUNKS = (
    "the data section's CRC does not match though every message chunk is intact: "
    "the run's metadata (provenance or summary) may be damaged"
)


def _intact(rec: Any, body: bytes) -> bool:
    """Whether a record found while resynchronising (or an attachment) passes its own checks."""
    if isinstance(rec, Chunk):
        if rec.uncompressed_crc == 0:
            return False
        try:
            breakup_chunk(rec, validate_crc=True)
        except Exception:  # noqa: BLE001 - not an intact chunk
            return False
        return True
    if isinstance(rec, Metadata):
        return rec.name in (META_NAME, SUMMARY_NAME)
    if isinstance(rec, Attachment):  # its last 4 bytes: the CRC of every field before them
        crc = int.from_bytes(body[-4:], "little")
        return crc == 0 or zlib.crc32(body[:-4]) == crc
    return isinstance(rec, DataEnd)
