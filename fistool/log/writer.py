"""MCAP log writer: the runner's tick sink.

``/state`` is protobuf with a schema generated from the run's record layout
(:mod:`fistool.log.encoding`; the layout itself, with units and meanings, rides in the channel's
metadata); ``/tf`` is JSON ``foxglove.FrameTransform``. Both are read by Foxglove and by any
MCAP library without fistool. log_time = publish_time = simulated time. Ticks are encoded and
handed to the SDK in batches of :data:`BATCH_TICKS` (in tick order, each tick's ``/state`` then
its ``/tf``), and every batch is written by :meth:`McapSink.flush`, which the runner calls every
simulated second, so a killed run loses at most that; a finished or interrupted run writes all
it buffered and ends with a ``summary`` metadata record and MCAP's footer.

Written with Foxglove's own SDK (``foxglove-sdk``, its MCAP writer in Rust): 2.2 us a message
against 11.6 us for the ``mcap`` package's Python writer (measured, 1.6 kB messages), the
largest single cost of the log at 500 Hz. Each sink has a ``Context`` of its own, so runs in
one process never share a channel, and compresses on the calling thread (suites run a worker
per core).
"""

from __future__ import annotations

import contextlib
import errno
import json
import logging
import os
import re
from pathlib import Path
from typing import Any

import foxglove
import numpy as np
import orjson
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from numpy.typing import NDArray

from fistool.errors import LogFormatError, OutputFileError
from fistool.files import make_folder
from fistool.log.encoding import TickEncoder, file_descriptor_set
from fistool.log.schema import (
    FRAME_TRANSFORM_SCHEMA,
    LAYOUT_KEY,
    META_NAME,
    MJCF_ATTACHMENT,
    PROFILE,
    STATE_MESSAGE,
    STATE_SCHEMA_NAME,
    STATE_TOPIC,
    SUMMARY_NAME,
    TF_TOPIC,
)
from fistool.records import RecordLayout


def check_log_path(path: str | Path) -> Path:
    """The log path, with its folder created; :class:`LogFormatError` if it cannot be written."""
    p = Path(path)
    if p.exists() and p.is_dir():
        raise LogFormatError(str(p), "is a folder; give a file name ending in .mcap")
    if p.exists() and not p.is_file():  # opening a FIFO for writing would wait for a reader
        raise LogFormatError(
            str(p), "is not a regular file (a device or a pipe); choose another --out"
        )
    try:
        make_folder(p.parent, p)
    except OutputFileError as err:
        raise LogFormatError(str(p), err.reason) from err
    if not os.access(p.parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise LogFormatError(str(p), "not writable; choose another --out")
    return p


class _WriteFailures(logging.Filter):
    """The SDK reports a failed message write as a warning per message (and raises only at the
    next flush, without the cause): keep the first cause for that error, drop the repeats."""

    PREFIX = "error logging message"

    def __init__(self) -> None:
        super().__init__()
        self.first: str | None = None

    def filter(self, record: logging.LogRecord) -> bool:
        msg = record.getMessage()
        if not msg.startswith(self.PREFIX):
            return True
        if self.first is None:
            self.first = msg
        return False

    def as_oserror(self, err: Exception) -> OSError:
        """The write failure as an ``OSError`` (the runner's and the CLI's disk-error path)."""
        cause, self.first = self.first or str(err), None
        code = re.search(r"code: (\d+)", cause)
        n = int(code.group(1)) if code else errno.EIO
        return OSError(n, os.strerror(n) if code else cause)


_FAILURES = _WriteFailures()
logging.getLogger("foxglove.log_sink_set").addFilter(_FAILURES)


def _meta_strings(meta: dict[str, Any]) -> dict[str, str]:
    return {k: v if isinstance(v, str) else json.dumps(v, default=str) for k, v in meta.items()}


#: Ticks buffered before they are encoded and written together. The SDK's write of one
#: uncompressed message takes 1.5 us in a tight loop and 5.7 us between controller ticks (whose
#: work evicts its code and data from the caches); a batch also encodes in one compiled call.
BATCH_TICKS = 50


class McapSink:
    """Writes a run to ``path`` as MCAP. Open it before the run: a bad path fails early."""

    def __init__(
        self, path: str | Path, compression: str = "zstd", tf_period_s: float = 0.02
    ) -> None:
        """``tf_period_s``: the base's FrameTransform is written every this many seconds (50 Hz
        is smooth in Foxglove's 3D panel; every state field is in ``/state`` at full rate).

        ``compression``: zstd chunks by default (Foxglove and every MCAP reader read zstd
        and lz4), at zstd's level 1: on a go1 utility run's records 4.5 us a message against
        8.0 us at its default level 3 (lz4: 3.3 us; uncompressed: 2.4 us), for logs 9-12 %
        larger (``bench_sim.py 60``: 15.4 and 12.2 MB per simulated minute for the clocked
        trot and leg utility, against 14.1 and 10.9 at level 3)."""
        self.path = check_log_path(path)
        comp = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}[compression]
        self._ctx = foxglove.Context()
        # Data-section CRC too: it covers the metadata, which have no CRC of their own.
        options = MCAPWriteOptions(
            compression=comp,
            compression_level=1 if compression == "zstd" else 0,
            profile=PROFILE,
            chunk_size=4 * 1024 * 1024,
            compression_threads=0,
            calculate_chunk_crcs=True,
            calculate_data_section_crc=True,
        )
        try:
            self._w = foxglove.open_mcap(
                self.path, allow_overwrite=True, context=self._ctx, writer_options=options
            )
        except Exception as err:  # the SDK raises its own error types for I/O failures
            raise LogFormatError(str(self.path), f"cannot open for writing ({err})") from err
        self._state_ch: foxglove.Channel | None = None
        self._tf_ch: foxglove.Channel | None = None
        self._enc: TickEncoder | None = None
        self._finished = False
        self.messages = 0
        self._tf_period_ns = int(round(tf_period_s * 1e9))
        self._next_tf_ns = 0

    def start(self, meta: dict[str, Any], mjcf_xml: str, layout: RecordLayout) -> None:
        ctx = self._ctx
        self._tf_ch = foxglove.Channel(
            TF_TOPIC,
            schema=foxglove.Schema(
                name="foxglove.FrameTransform",
                encoding="jsonschema",
                data=json.dumps(FRAME_TRANSFORM_SCHEMA).encode(),
            ),
            message_encoding="json",
            context=ctx,
        )
        self._state_ch = foxglove.Channel(
            STATE_TOPIC,
            schema=foxglove.Schema(
                name=STATE_SCHEMA_NAME,
                encoding="protobuf",
                data=file_descriptor_set(layout, STATE_MESSAGE),
            ),
            message_encoding="protobuf",
            context=ctx,
            metadata={LAYOUT_KEY: json.dumps(layout.to_json())},
        )
        self._enc = TickEncoder(layout)
        self._rows = np.zeros((BATCH_TICKS, layout.size))
        self._ns = np.zeros(BATCH_TICKS, dtype=np.int64)
        self._n = 0
        self._tf: list[tuple[int, int, bytes]] = []
        # The SDK's channel under its Python wrapper, whose type checks cost 3 us a message
        # (the wrapper's own log where a future SDK has no `base`).
        base = getattr(self._state_ch, "base", None)
        self._log_state = base.log if base is not None else self._log_wrapped
        self._pos = layout.cols("base.pos.*")
        self._quat = layout.cols("base.quat.*")  # w, x, y, z
        self._w.write_metadata(META_NAME, _meta_strings(meta))
        self._w.attach(
            log_time=0,
            create_time=0,
            name=MJCF_ATTACHMENT,
            media_type="application/xml",
            data=mjcf_xml.encode(),
        )
        self._w.flush()

    def tick(self, t_s: float, record: NDArray[Any]) -> None:
        """Buffers a tick (``record`` is copied); a full batch is written first."""
        n = self._n
        if n == len(self._ns):
            self._drain()
            n = 0
        self._rows[n] = record
        ns = int(round(t_s * 1e9))
        self._ns[n] = ns
        self._n = n + 1
        if ns < self._next_tf_ns:
            return
        self._next_tf_ns += self._tf_period_ns
        x, y, z = record[self._pos].tolist()
        qw, qx, qy, qz = record[self._quat].tolist()
        tf = {
            "timestamp": {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000},
            "parent_frame_id": "world",
            "child_frame_id": "base",
            "translation": {"x": x, "y": y, "z": z},
            "rotation": {"x": qx, "y": qy, "z": qz, "w": qw},
        }
        self._tf.append((n, ns, orjson.dumps(tf)))

    def _drain(self) -> None:
        """Write the buffered ticks, each tick's state then its transform, in tick order."""
        n = self._n
        if not n:
            return
        self._n = 0
        enc = self._enc
        assert enc is not None and self._tf_ch is not None
        buf = enc.encode_rows(self._rows[:n])
        log_state, ns = self._log_state, self._ns[:n].tolist()
        tf, self._tf = self._tf, []
        tf_log = self._tf_ch.log
        j = 0
        for i in range(n):
            log_state(buf[i].tobytes(), ns[i], None)
            if j < len(tf) and tf[j][0] == i:
                tf_log(tf[j][2], log_time=tf[j][1])
                j += 1
        self.messages += n + len(tf)

    def _log_wrapped(self, data: bytes, log_time: int, sink_id: int | None) -> None:
        assert self._state_ch is not None
        self._state_ch.log(data, log_time=log_time)

    def flush(self) -> None:
        """Write what is buffered. Raises ``OSError`` if the file could not be written (a
        full disk: the SDK reports it here, at the first flush after it)."""
        try:
            if self._enc is not None:
                self._drain()
            self._w.flush()
        except RuntimeError as err:
            raise _FAILURES.as_oserror(err) from err

    def finish(self, summary: dict[str, Any]) -> None:
        if self._finished:
            return
        self._finished = True
        self.flush()  # the summary follows every message in the file
        try:
            self._w.write_metadata(SUMMARY_NAME, _meta_strings({"summary": summary}))
            self._close()
        except RuntimeError as err:
            raise _FAILURES.as_oserror(err) from err

    def _close(self) -> None:
        for ch in (self._state_ch, self._tf_ch):
            if ch is not None:
                ch.close()
        self._w.close()

    def abort(self) -> None:
        """Close the file as it stands (an unfinished log the reader still reads)."""
        if not self._finished:
            self._finished = True
            with contextlib.suppress(Exception):  # e.g. a full disk: what is written stays
                if self._enc is not None:
                    self._drain()
                self._close()
