"""The /state encoding: fixed-layout protobuf, checked against protobuf's own parser and the
official MCAP protobuf decoder, and every decoded record against the generated JSON schema."""

from __future__ import annotations

import jsonschema
import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from fistool.log.encoding import TickEncoder, decode_payloads, file_descriptor_set
from fistool.log.reader import read_log
from fistool.log.record import run_and_log
from fistool.log.schema import STATE_SCHEMA_NAME, STATE_TOPIC
from fistool.records import Field, RecordLayout, identifier, per_leg, vector

LAYOUT = RecordLayout(
    (
        *vector("base.pos", "m", "p"),
        Field("joint.q", "rad", "q", count=200),  # a packed array longer than 127 bytes
        Field("n", "", "count", "int"),
        *per_leg("foot", ("LF", "R1"), [Field("contact", kind="int"), *vector("force", "N", "f")]),
        Field("belts.belt-1", "m/s", "a name protobuf cannot take as it is"),
        Field("ints", kind="int", count=2),
    )
)
F32 = st.floats(width=32, allow_nan=False)
I32 = st.integers(-(2**31), 2**31 - 1)


def _values(data: st.DataObject) -> np.ndarray:
    v = np.array(data.draw(st.lists(F32, min_size=LAYOUT.size, max_size=LAYOUT.size)))
    ints = LAYOUT.int_columns
    v[ints] = data.draw(st.lists(I32, min_size=len(ints), max_size=len(ints)))
    return v


def _message_class(layout: RecordLayout):
    fds = descriptor_pb2.FileDescriptorSet.FromString(file_descriptor_set(layout, "State"))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName("fistool.State"))


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_every_float32_and_int32_round_trips_exactly(data):
    v = _values(data)
    enc = TickEncoder(LAYOUT)
    raw = enc.encode(v)
    assert len(raw) == enc.length
    out = decode_payloads(LAYOUT, [raw, raw])
    assert out.shape == (2, LAYOUT.size)
    assert np.array_equal(out[0], v) and np.array_equal(out[1], v)


def _leaves(msg, layout: RecordLayout) -> np.ndarray:
    """Every leaf of a parsed protobuf message, by the layout's field names, in layout order."""
    out = []
    for f in layout.fields:
        node = msg
        for part in f.name.split("."):
            node = getattr(node, identifier(part))
        out += list(node) if f.count else [node]
    return np.array(out, dtype=float)


@settings(max_examples=30, deadline=None)
@given(st.data())
def test_protobufs_own_parser_reads_what_we_write(data):
    v = _values(data)
    msg = _message_class(LAYOUT).FromString(TickEncoder(LAYOUT).encode(v))
    assert np.array_equal(_leaves(msg, LAYOUT), v)


def test_messages_of_another_layout_are_refused():
    enc = TickEncoder(LAYOUT)
    raw = enc.encode(np.zeros(LAYOUT.size))
    with pytest.raises(ValueError, match="length"):
        decode_payloads(LAYOUT, [raw, raw[:-4]])
    bad = bytearray(raw)
    bad[0] ^= 0x08  # the first tag
    with pytest.raises(ValueError, match="framing"):
        decode_payloads(LAYOUT, [raw, bytes(bad)])


@pytest.fixture(scope="module")
def split_log(tmp_path_factory):
    """1 s of the split walkway: belts and boards (surface labels), the utility controller."""
    out = tmp_path_factory.mktemp("enc") / "split.mcap"
    run_and_log("split-walkway-1", ["duration_s=1"], out=out)
    return out


def test_the_official_decoder_reads_every_state_message_as_we_do(split_log):
    ours = read_log(split_log)
    layout = ours.layouts[STATE_TOPIC]
    mine = ours.values(STATE_TOPIC)
    with open(split_log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = [
            (schema.name, msg)
            for schema, _, _, msg in reader.iter_decoded_messages(topics=[STATE_TOPIC])
        ]
    assert len(decoded) == len(mine) == 500
    assert {s for s, _ in decoded} == {STATE_SCHEMA_NAME}
    for row, (_, msg) in zip(mine, decoded, strict=True):
        assert np.array_equal(_leaves(msg, layout), row, equal_nan=True)


def test_every_decoded_record_validates_against_the_generated_schema(split_log):
    log = read_log(split_log)
    schema = log.layouts[STATE_TOPIC].json_schema(STATE_SCHEMA_NAME)
    validator = jsonschema.Draft202012Validator(schema)
    records = log.records(STATE_TOPIC)
    surfaces = set()
    for _, rec in records:
        validator.validate(rec)
        surfaces |= {rec["foot"][leg]["surface"] for leg in rec["foot"]}
    assert {"ground"} < surfaces or len(surfaces) > 1  # boards or belts under the feet


def test_a_log_whose_messages_do_not_fit_their_layout_is_one_clear_error(tmp_path):
    from mcap.writer import Writer

    from fistool.errors import LogFormatError
    from fistool.log.frames import load_frames
    from fistool.log.schema import LAYOUT_KEY, PROFILE

    p = tmp_path / "odd.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start(profile=PROFILE, library="test")
        sid = w.register_schema(STATE_SCHEMA_NAME, "protobuf", file_descriptor_set(LAYOUT, "State"))
        import json

        ch = w.register_channel(
            STATE_TOPIC, "protobuf", sid, metadata={LAYOUT_KEY: json.dumps(LAYOUT.to_json())}
        )
        w.add_message(ch, 0, TickEncoder(LAYOUT).encode(np.zeros(LAYOUT.size)), 0)
        w.add_message(ch, 1, b"\x0d\x00\x00\x00\x00", 1)  # valid protobuf, another layout
        w.add_metadata("summary", {"summary": "{}"})  # a finished run's
        w.finish()
    with pytest.raises(LogFormatError, match="/state messages do not match their layout"):
        load_frames(p)
