"""Damaged logs: every CRC and framing check made, damage reported with its time span, never
read as good data; column accessors built without generating code from the log's keys."""

from __future__ import annotations

import warnings
from pathlib import Path

import orjson
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer

from fistool.errors import DamagedLogWarning, LogFormatError
from fistool.log.frames import load_frames, to_frame
from fistool.log.reader import read_log
from fistool.log.record import run_and_log


@pytest.fixture(scope="module")
def log3(tmp_path_factory):
    """A 2.5 s run: three chunks (the writer flushes every simulated second)."""
    out = tmp_path_factory.mktemp("damage") / "stand.mcap"
    run_and_log("stand", ["duration_s=2.5"], out=out)
    data = out.read_bytes()
    with open(out, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    return out, data, read_log(out), chunks


def _write(tmp_path: Path, data: bytes | bytearray, name: str = "bad.mcap") -> Path:
    p = tmp_path / name
    p.write_bytes(bytes(data))
    return p


def _flip(data: bytes, pos: int, bit: int = 0x10) -> bytearray:
    d = bytearray(data)
    d[pos] ^= bit
    return d


def test_a_flipped_byte_in_a_chunk_loses_that_chunks_seconds_only(log3, tmp_path):
    path, data, good, chunks = log3
    assert len(chunks) == 3
    c = chunks[1]
    bad = read_log(_write(tmp_path, _flip(data, c.chunk_start_offset + c.chunk_length // 2)))
    assert len(bad.damaged) == 1
    span = bad.damaged[0]
    assert span.reason in ("chunk CRC mismatch", "chunk does not decompress or parse")
    # The lost span is bounded by the intact neighbours: the last message before it and the first after.
    assert span.start_s == pytest.approx(chunks[0].message_end_time / 1e9)
    assert span.end_s == pytest.approx(chunks[2].message_start_time / 1e9)
    kept = [m for m in good.messages["/state"] if not span.start_s < m[0] / 1e9 < span.end_s]
    assert bad.messages["/state"] == kept and len(kept) < len(good.messages["/state"])
    assert bad.meta == good.meta and bad.summary == good.summary and not bad.unfinished


def test_a_damaged_record_length_resynchronises_at_the_next_chunk(log3, tmp_path):
    path, data, good, chunks = log3
    c = chunks[1]
    # The chunk record's 8-byte length follows its opcode: make it point far beyond the file.
    bad = read_log(_write(tmp_path, _flip(data, c.chunk_start_offset + 6, 0x01)))
    assert [s.reason for s in bad.damaged] == ["record framing"]
    assert bad.messages["/state"][-1] == good.messages["/state"][-1]  # the third chunk is read
    assert bad.summary == good.summary


def test_damaged_metadata_is_reported_by_the_data_section_crc(log3, tmp_path):
    path, data, good, chunks = log3
    at = data.index(b"scenario_text")  # the provenance record, outside every chunk
    bad = read_log(_write(tmp_path, _flip(data, at + 3)))
    assert len(bad.damaged) == 1 and bad.damaged[0].start_s is None
    assert "metadata" in bad.damaged[0].reason
    assert bad.messages == good.messages


def test_the_first_chunks_loss_keeps_the_channels_defined_in_it(log3, tmp_path):
    path, data, good, chunks = log3
    c = chunks[0]
    bad = read_log(_write(tmp_path, _flip(data, c.chunk_start_offset + c.chunk_length // 2)))
    assert bad.damaged[0].start_s is None  # from the start
    assert bad.damaged[0].end_s == pytest.approx(chunks[1].message_start_time / 1e9)
    # /state was defined in that chunk; the summary section's copy names the later messages.
    assert bad.messages["/state"][-1] == good.messages["/state"][-1]


def test_analysis_of_a_damaged_log_warns_and_lists_the_lost_spans(log3, tmp_path):
    from fistool.analysis.report import analyze

    path, data, good, chunks = log3
    c = chunks[1]
    p = _write(tmp_path, _flip(data, c.chunk_start_offset + c.chunk_length // 3))
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        load_frames(p)
    assert any(issubclass(x.category, DamagedLogWarning) for x in w)
    s = analyze(p).summary
    assert s["damaged"] == [
        {
            "start_s": pytest.approx(chunks[0].message_end_time / 1e9),
            "end_s": pytest.approx(chunks[2].message_start_time / 1e9),
            "reason": s["damaged"][0]["reason"],
        }
    ]
    assert s["damaged"][0]["reason"].startswith("chunk ")
    assert any("damaged log: messages from" in x for x in s["warnings"])


@pytest.mark.fuzz
@given(
    frac=st.floats(0.0, 1.0, exclude_max=True), bit=st.sampled_from([1, 2, 4, 8, 16, 32, 64, 128])
)
@example(frac=0.0, bit=1)  # the magic itself
@example(frac=0.9999, bit=128)  # the footer
def test_any_flipped_bit_is_an_error_or_reported_or_changes_nothing(log3, tmp_path, frac, bit):
    path, data, good, chunks = log3
    pos = int(frac * len(data))
    p = _write(tmp_path, _flip(data, pos, bit), "flip.mcap")
    try:
        bad = read_log(p)
    except LogFormatError:
        return  # a clean error naming the file
    if bad.damaged:
        return
    # Nothing reported: then nothing that fistool reads may differ (the summary section's
    # indexes are not read, so damage there is harmless).
    assert bad.messages == good.messages and bad.meta == good.meta
    assert bad.summary == good.summary and bad.mjcf == good.mjcf


def test_column_accessors_take_any_key_without_running_it(tmp_path):
    odd = "a'](); import os; os._exit(3) #"
    msgs = [
        (0, {odd: 1.0, "x": [2.0, {"]": 3.0}], "s": "text"}),
        (1, {odd: 4.0, "x": [5.0, {"]": 6.0}], "s": "u"}),
    ]
    df = to_frame(msgs)
    assert list(df.columns) == [odd, "x.0", "x.1.]", "s"]
    assert df[odd].tolist() == [1.0, 4.0] and df["x.1.]"].tolist() == [3.0, 6.0]
    # The same through a crafted log file.
    p = tmp_path / "odd.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start(profile="fistool")
        ch = w.register_channel("/state", "json", w.register_schema("s", "jsonschema", b"{}"))
        for t, m in msgs:
            w.add_message(ch, t, orjson.dumps(m), t)
        w.add_metadata("summary", {"summary": "{}"})  # a finished run's
        w.finish()
    assert load_frames(p).state[odd].tolist() == [1.0, 4.0]
