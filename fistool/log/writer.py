"""MCAP log writer: the runner's tick sink.

``/state`` is protobuf with a schema generated from the run's record layout
(:mod:`fistool.log.encoding`; the layout itself, with units and meanings, rides in the channel's
metadata); ``/tf`` is JSON ``foxglove.FrameTransform``. Both are read by Foxglove and by any
MCAP library without fistool. log_time = publish_time = simulated time. The file is flushed
every simulated second (the runner calls :meth:`McapSink.flush`), so a killed run loses at most
that; a finished run ends with a ``summary`` metadata record and MCAP's footer.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
from typing import Any

import orjson
from mcap.writer import CompressionType, Writer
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


def _meta_strings(meta: dict[str, Any]) -> dict[str, str]:
    return {k: v if isinstance(v, str) else json.dumps(v, default=str) for k, v in meta.items()}


class McapSink:
    """Writes a run to ``path`` as MCAP. Open it before the run: a bad path fails early."""

    def __init__(
        self, path: str | Path, compression: str = "zstd", tf_period_s: float = 0.02
    ) -> None:
        """``tf_period_s``: the base's FrameTransform is written every this many seconds (50 Hz
        is smooth in Foxglove's 3D panel; every state field is in ``/state`` at full rate).

        ``compression``: zstd chunks by default (Foxglove and every MCAP reader read zstd
        and lz4; zstd's files were 43 % the size of lz4's at the same write and read time)."""
        self.path = check_log_path(path)
        try:
            self._f = open(self.path, "wb")  # noqa: SIM115 - closed in finish()
        except OSError as err:
            raise LogFormatError(
                str(self.path), f"cannot open for writing ({err.strerror})"
            ) from err
        comp = {
            "zstd": CompressionType.ZSTD,
            "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE,
        }[compression]
        # Data-section CRC too: it covers the metadata, which have no CRC of their own.
        self._w = Writer(
            self._f, compression=comp, chunk_size=4 * 1024 * 1024, enable_data_crcs=True
        )
        self._state_ch: int | None = None
        self._tf_ch: int | None = None
        self._enc: TickEncoder | None = None
        self._finished = False
        self.messages = 0
        self._tf_period_ns = int(round(tf_period_s * 1e9))
        self._next_tf_ns = 0

    def start(self, meta: dict[str, Any], mjcf_xml: str, layout: RecordLayout) -> None:
        from fistool import __version__

        w = self._w
        w.start(profile=PROFILE, library=f"fistool {__version__}")
        tf_schema = w.register_schema(
            "foxglove.FrameTransform", "jsonschema", json.dumps(FRAME_TRANSFORM_SCHEMA).encode()
        )
        self._tf_ch = w.register_channel(TF_TOPIC, "json", tf_schema)
        state_schema = w.register_schema(
            STATE_SCHEMA_NAME, "protobuf", file_descriptor_set(layout, STATE_MESSAGE)
        )
        self._state_ch = w.register_channel(
            STATE_TOPIC,
            "protobuf",
            state_schema,
            metadata={LAYOUT_KEY: json.dumps(layout.to_json())},
        )
        self._enc = TickEncoder(layout)
        self._pos = layout.cols("base.pos.*")
        self._quat = layout.cols("base.quat.*")  # w, x, y, z
        w.add_metadata(META_NAME, _meta_strings(meta))
        w.add_attachment(0, 0, MJCF_ATTACHMENT, "application/xml", mjcf_xml.encode())
        w.flush()

    def tick(self, t_s: float, record: NDArray[Any]) -> None:
        w, enc = self._w, self._enc
        assert enc is not None and self._state_ch is not None and self._tf_ch is not None
        ns = int(round(t_s * 1e9))
        w.add_message(self._state_ch, ns, enc.encode(record), ns)
        self.messages += 1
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
        w.add_message(self._tf_ch, ns, orjson.dumps(tf), ns)
        self.messages += 1

    def flush(self) -> None:
        self._w.flush()

    def finish(self, summary: dict[str, Any]) -> None:
        if self._finished:
            return
        self._finished = True
        self._w.flush()  # the summary follows every message in the file
        self._w.add_metadata(SUMMARY_NAME, _meta_strings({"summary": summary}))
        self._w.finish()
        self._f.close()

    def abort(self) -> None:
        """Close the file as it stands (an unfinished log the reader still reads)."""
        if not self._finished:
            self._finished = True
            try:
                self._w.flush()
            except OSError:
                pass  # e.g. a full disk: what is already written stays readable
            finally:
                with contextlib.suppress(OSError):
                    self._f.close()
