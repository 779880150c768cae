"""Record layouts: declared fields, their columns, and the schemas generated from them."""

from __future__ import annotations

import jsonschema
import numpy as np
import pytest

from fistool.records import Field, RecordLayout, per_leg, prefixed, vector


def _layout() -> RecordLayout:
    foot = [
        Field("contact", "", "touching", "int"),
        *vector("force", "N", "force"),
        Field("surface", "", "under it", "int", labels=("", "ground", "belt-1")),
    ]
    return RecordLayout(
        (
            *vector("base.pos", "m", "position"),
            Field("joint.q", "rad", "angles", count=3),
            *per_leg("foot", ("LF", "RH"), foot),
            *prefixed("ctrl", [Field("steps", "", "steps", "int")]),
        )
    )


def test_columns_follow_the_declaration_with_arrays_expanded():
    L = _layout()
    assert L.columns[:6] == [
        "base.pos.x",
        "base.pos.y",
        "base.pos.z",
        "joint.q.0",
        "joint.q.1",
        "joint.q.2",
    ]
    assert L.size == len(L.columns) == 3 + 3 + 2 * 5 + 1
    assert L.columns[6:11] == [
        "foot.LF.contact",
        "foot.LF.force.x",
        "foot.LF.force.y",
        "foot.LF.force.z",
        "foot.LF.surface",
    ]
    assert L.int_columns.tolist() == [6, 10, 11, 15, 16]


def test_patterns_pick_one_path_part_per_star_in_leg_order():
    L = _layout()
    cols = L.columns
    assert [cols[i] for i in L.cols("foot.*.force.*")] == [
        f"foot.{leg}.force.{a}" for leg in ("LF", "RH") for a in "xyz"
    ]
    assert [cols[i] for i in L.cols("foot.*.contact")] == ["foot.LF.contact", "foot.RH.contact"]
    assert L.cols("joint.q").tolist() == [3, 4, 5] and L.cols("ctrl.steps").tolist() == [16]
    with pytest.raises(KeyError, match="no record field matches"):
        L.cols("foot.*.torque")


def test_bad_declarations_are_refused_with_the_field_named():
    with pytest.raises(ValueError, match="declared twice: a.b"):
        RecordLayout((Field("a.b"), Field("a.b")))
    with pytest.raises(ValueError, match="'a' is also a node of 'a.b'"):
        RecordLayout((Field("a"), Field("a.b")))
    for bad in ("a..b", "a.0", "", "a b"):
        with pytest.raises(ValueError, match="parts must be names"):
            Field(bad)
    with pytest.raises(ValueError, match="only int fields have labels"):
        Field("s", labels=("x",))


def test_unflatten_validates_against_the_generated_json_schema():
    L = _layout()
    v = np.arange(L.size, dtype=float)
    v[L.cols("foot.*.surface")] = [2, 0]
    rec = L.unflatten(v)
    assert rec["foot"]["LF"]["surface"] == "belt-1" and rec["foot"]["RH"]["surface"] == ""
    assert rec["joint"]["q"] == [3.0, 4.0, 5.0] and rec["ctrl"]["steps"] == 16
    schema = L.json_schema("t")
    jsonschema.validate(rec, schema)
    rec["foot"]["LF"]["extra"] = 1.0  # a field the layout does not declare
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(rec, schema)
    del rec["foot"]["LF"]["extra"], rec["joint"]["q"][0]  # an array one short
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(rec, schema)


def test_the_layout_round_trips_as_json_and_documents_every_field():
    L = _layout()
    assert RecordLayout.from_json(L.to_json()) == L
    md = L.markdown().splitlines()
    assert len(md) == 2 + len(L.fields)
    assert "| `joint.q.0..2` | rad | float32[3] | angles |" in md
