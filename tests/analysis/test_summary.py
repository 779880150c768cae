"""summary.json as typed records: built through the declaration, validated by its schema."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest

from fistool.analysis.report import analyze_log
from fistool.analysis.summary import (
    Recovery,
    Summary,
    build,
    json_schema,
    path_problem,
    schema_document,
)
from fistool.log.record import run_and_log

DOC = Path(__file__).parents[2] / "docs" / "summary-schema.md"


def test_the_summary_document_is_the_generated_one():
    assert DOC.read_text() == schema_document(), (
        "docs/summary-schema.md is stale: run `python -m fistool.analysis.summary > "
        "docs/summary-schema.md`"
    )


@pytest.fixture(scope="module")
def summaries(tmp_path_factory):
    """Runs with recoveries, boards and belts, and a fall: every table of the schema filled."""
    tmp = tmp_path_factory.mktemp("summ")
    out = []
    for name, sets in (
        ("push-forward", ["duration_s=3.5"]),  # a push, the utility controller
        ("split-walkway-1", ["duration_s=2.5"]),  # belts and boards
        ("stand", ["duration_s=1.5", "pushes=[{t_s=0.3, duration_s=0.1, impulse_Ns_per_kg=8}]"]),
    ):
        log = tmp / f"{name}.mcap"
        run_and_log(name, sets, out=log)
        analyze_log(log, tmp / name, figures=False)
        out.append(json.loads((tmp / name / "summary.json").read_text()))
    return out


def test_every_summary_written_validates_against_the_generated_schema(summaries):
    validator = jsonschema.Draft202012Validator(json_schema())
    kinds = set()
    for s in summaries:
        validator.validate(s)
        kinds |= {r["kind"] for r in s["recoveries"]}
    assert "push" in kinds and any(s["fell"] for s in summaries)
    split = summaries[1]["steps_by_surface"]  # the belt legs step on the belt, by its name
    assert sum(v.get("belt", 0) for v in split.values()) > 0


def test_the_schema_refuses_what_the_declaration_does_not_hold(summaries):
    validator = jsonschema.Draft202012Validator(json_schema())
    s = json.loads(json.dumps(summaries[0]))
    s["segments"][0]["cot"]["joules"] = 1.0
    assert not validator.is_valid(s)
    s = json.loads(json.dumps(summaries[0]))
    del s["attitude"]["roll_p95_rad"]
    assert not validator.is_valid(s)


def test_build_names_the_path_of_what_is_missing_undeclared_or_mistyped(summaries):
    s = json.loads(json.dumps(summaries[0]))
    assert isinstance(build(Summary, s), Summary)
    rec = dict(s["recoveries"][0])
    del rec["band_mps"]
    with pytest.raises(ValueError, match=r"recovery: missing band_mps"):
        build(Recovery, rec, "recovery")
    s["segments"][0]["extra_m"] = 1.0
    with pytest.raises(ValueError, match=r"summary\.segments\.0: undeclared extra_m"):
        build(Summary, s)
    s = json.loads(json.dumps(summaries[0]))
    s["steps"]["LF"] = 1.5
    with pytest.raises(ValueError, match=r"summary\.steps\.LF: expected an integer, got 1.5"):
        build(Summary, s)
    s["steps"]["LF"] = None
    with pytest.raises(ValueError, match=r"summary\.steps\.LF: null"):
        build(Summary, s)


@pytest.mark.parametrize(
    "path, problem",
    [
        ("fell", None),
        ("segments.1.gait", None),
        ("segments.-1.cot.abs", None),
        ("steps.LF", None),
        ("steps_by_surface.LF.board", None),
        ("recoveries.0.time_s", None),
        ("segments.1.gaits", "did you mean gait"),
        ("recoveries.first.time_s", "a list: give an item number"),
        ("duration_s.max", "is a number, it has no 'max'"),
        ("nope", "the summary has no field 'nope'"),
    ],
)
def test_expectation_paths_are_checked_against_the_schema(path, problem):
    got = path_problem(path)
    assert (got is None) if problem is None else (problem in got)
