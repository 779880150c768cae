"""``fistool analyze log``: a log becomes a report folder a person reads and CI can gate on.

Writes ``index.html`` (self-contained, figures embedded), ``report.md``, figures (PNG and SVG),
tables (CSV and parquet), ``foxglove_layout.json`` and ``summary.json`` (schema in
``docs/summary-schema.md``; the fields CI expectations address).
"""

from __future__ import annotations

import base64
import html
import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fistool.analysis import figures as fig
from fistool.analysis.attitude import attitude_excursions
from fistool.analysis.contacts import (
    ContactParams,
    contact_events,
    legs_of,
    steps_per_leg,
    steps_per_surface,
)
from fistool.analysis.cot import cost_of_transport
from fistool.analysis.gait import GaitParams, segment_gait, strides
from fistool.analysis.recovery import RecoveryParams, recovery_metrics
from fistool.analysis.segments import command_segments, scenario_of
from fistool.analysis.summary import SCHEMA, Summary, build, to_json
from fistool.errors import DamagedLogWarning, LogFormatError, ParameterError, UnfinishedLogWarning
from fistool.files import atomic_path, make_folder, write_text
from fistool.log.frames import LogFrames, load_frames
from fistool.sim.schedules import disturbances


@dataclass
class Analysis:
    """Everything computed from one log."""

    summary: dict[str, Any]
    events: pd.DataFrame
    strides: pd.DataFrame
    segments: pd.DataFrame
    frames: LogFrames
    warnings: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    thresholds: dict[str, float] = field(default_factory=dict)  # the utility controller's


def _clean(x: Any) -> Any:
    """JSON-safe: NaN/inf -> None, numpy scalars -> Python."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def analyze(
    path: str | Path,
    start_s: float | None = None,
    end_s: float | None = None,
    settle_s: float = 1.0,
) -> Analysis:
    """Metrics of a log (no files written)."""
    caught: list[str] = []
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always", UnfinishedLogWarning)
        warnings.simplefilter("always", DamagedLogWarning)
        frames = load_frames(path, start_s, end_s, topics=("/state",))
    caught += [str(x.message) for x in w]
    state = frames.state
    if state.empty:
        raise LogFormatError(str(path), "holds no /state messages in the chosen time span")
    meta = frames.meta
    params = meta.get("params", {})
    if not isinstance(params, dict):
        raise LogFormatError(str(path), "its scenario parameters (metadata 'params') are damaged")
    legs = legs_of(state)
    t0, t1 = float(state.index[0]), float(state.index[-1])
    events = contact_events(state, ContactParams())
    st = strides(events, legs, GaitParams())
    mass = float(meta.get("mass_kg", 1.0))
    sc = scenario_of(params, str(path))
    duration = float(params.get("duration_s", t1))
    segs = [s for s in command_segments(sc, duration, settle_s) if s.end_s > t0 and s.start_s < t1]
    seg_rows = []
    for s in segs:
        a, b = max(s.settled_s, t0), min(s.end_s, t1)
        g = segment_gait(st, legs, a, b, events)
        sel = state[(state.index >= a) & (state.index <= b)]
        speed = float(sel["base.v_over_surface"].mean()) if len(sel) else float("nan")
        ev = events[(events["touchdown_s"] >= a) & (events["liftoff_s"] <= b)]
        stance = {
            l: {
                "mean": float(ev[ev["leg"] == l]["stance_s"].mean())
                if (ev["leg"] == l).any()
                else None,
                "std": float(ev[ev["leg"] == l]["stance_s"].std())
                if (ev["leg"] == l).sum() > 1
                else None,
            }
            for l in legs
        }
        seg_rows.append(
            {
                **s.as_dict(),
                **g,
                "speed_mps": speed,
                "stance_s": stance,
                "cot": cost_of_transport(state, mass, a, b),
                "attitude": attitude_excursions(state, a, b),
            }
        )
    summ = frames.summary or {}
    fell = bool(summ.get("fell", False))
    fall_t = summ.get("fall_time_s")
    recs = [
        recovery_metrics(state, events, d.as_dict(), fall_t, RecoveryParams())
        for d in disturbances(sc, duration)
        if t0 <= d.t_s <= t1
    ]
    stance_all = {l: events[events["leg"] == l]["stance_s"].dropna() for l in legs}
    summary = {
        "schema": SCHEMA,
        "log": str(path),
        "scenario": meta.get("scenario"),
        "robot": meta.get("robot"),
        "controller": params.get("controller", {}).get("kind"),
        "seed": meta.get("seed"),
        "unfinished": frames.unfinished,
        "damaged": [span.as_dict() for span in frames.damaged],
        "span_s": [t0, t1],
        "duration_s": summ.get("duration_s", t1),
        "fell": fell,
        "fall_time_s": fall_t,
        "fall_reason": summ.get("fall_reason", ""),
        "distance_m": summ.get("distance_m"),
        "mean_speed_mps": summ.get("mean_speed_mps"),
        "attitude": attitude_excursions(state, t0 + settle_s, t1),
        "steps": steps_per_leg(events, legs),
        "steps_by_surface": steps_per_surface(events, legs),
        "stance_s": {
            l: {
                "mean": float(v.mean()) if len(v) else None,
                "std": float(v.std()) if len(v) > 1 else None,
                "cv": float(v.std() / v.mean()) if len(v) > 1 and v.mean() > 0 else None,
            }
            for l, v in stance_all.items()
        },
        "segments": seg_rows,
        "recoveries": recs,
        "warnings": caught,
        "notes": list(summ.get("notes", [])),
    }
    # Through the declared records: a missing or undeclared field fails here, by its path.
    summary = to_json(build(Summary, _clean(summary)))
    seg_df = (
        pd.json_normalize(summary["segments"], sep=".") if summary["segments"] else pd.DataFrame()
    )
    u = sc.controller.utility
    thresholds = (
        {"U_bar": u.utility_threshold, "U*_bar": u.marginal_utility_threshold}
        if sc.controller.kind == "utility"
        else {}
    )
    return Analysis(summary, events, st, seg_df, frames, caught, thresholds=thresholds)


def foxglove_layout(legs: list[str]) -> dict[str, Any]:
    """A Foxglove layout: gait as state transitions, phase-portrait XY plot, 3D following the base."""
    return {
        "configById": {
            "3D!base": {
                "followTf": "base",
                "followMode": "follow-pose",
                "scene": {},
                "topics": {"/tf": {"visible": True}},
            },
            "StateTransitions!gait": {
                "paths": [
                    {"value": f"/state.ctrl.legs.{l}.swing", "timestampMethod": "receiveTime"}
                    for l in legs
                ]
                + [
                    {"value": f"/state.foot.{l}.contact", "timestampMethod": "receiveTime"}
                    for l in legs
                ],
                "isSynced": True,
            },
            "Plot!phase": {
                "title": "Phase portrait: fore foot x vs diagonal hind foot x (m, relative to hips)",
                "paths": [
                    {
                        "value": "/state.foot.RF.x_hip",
                        "enabled": True,
                        "timestampMethod": "receiveTime",
                    },
                    {
                        "value": "/state.foot.LF.x_hip",
                        "enabled": True,
                        "timestampMethod": "receiveTime",
                    },
                ],
                "xAxisVal": "custom",
                "xAxisPath": {"value": "/state.foot.LH.x_hip", "enabled": True},
                "showLegend": True,
            },
            "Plot!speed": {
                "paths": [
                    {
                        "value": "/state.base.v_over_surface",
                        "enabled": True,
                        "timestampMethod": "receiveTime",
                    },
                    {"value": "/state.cmd.vx", "enabled": True, "timestampMethod": "receiveTime"},
                ],
                "xAxisVal": "timestamp",
                "showLegend": True,
            },
        },
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row",
            "first": "3D!base",
            "second": {
                "direction": "column",
                "first": "StateTransitions!gait",
                "second": {
                    "direction": "row",
                    "first": "Plot!phase",
                    "second": "Plot!speed",
                    "splitPercentage": 50,
                },
                "splitPercentage": 45,
            },
            "splitPercentage": 40,
        },
    }


def write_report(an: Analysis, out_dir: str | Path, figures: bool = True) -> list[Path]:
    """Write the report folder; returns the files written."""
    out = Path(out_dir)
    make_folder(out)
    s = an.summary
    legs = list(s["steps"].keys())
    files: list[Path] = []
    figs: dict[str, list[Path]] = {}
    if figures:
        from fistool.analysis.segments import Segment

        segs = [
            Segment(
                r["index"],
                r["start_s"],
                r["end_s"],
                r["settled_s"],
                r["command"],
                r["belts"],
                r["walking_speed_mps"],
            )
            for r in s["segments"]
        ]
        labels = {r["index"]: r["gait"] for r in s["segments"]}
        state = an.frames.state
        t_end = float(state.index[-1])
        made = {
            "gait_diagram": fig.gait_diagram(an.events, legs, segs, t_end, labels),
            "phase_portraits": fig.phase_portraits(state, segs, labels)
            if {"foot.LH.x_hip", "foot.RF.x_hip"} <= set(state.columns)
            else None,
            "utility": fig.utility_traces(state, legs, segs, an.thresholds),
            "cot": fig.cot_by_segment(s["segments"]),
            "recovery": fig.recovery_plot(state, s["recoveries"], RecoveryParams().band_mps),
        }
        for name, f in made.items():
            if f is not None:
                figs[name] = fig.save(f, out, name)
                files += figs[name]
    for name, df in (("contacts", an.events), ("strides", an.strides), ("segments", an.segments)):
        csv = out / f"{name}.csv"
        with atomic_path(csv) as tmp:
            df.to_csv(tmp, index=False)
        files.append(csv)
        try:
            pq = out / f"{name}.parquet"
            with atomic_path(pq) as tmp:
                df.to_parquet(tmp, index=False)
            files.append(pq)
        except ImportError:  # pyarrow absent: CSV only
            pass
    layout = out / "foxglove_layout.json"
    write_text(layout, json.dumps(foxglove_layout(legs), indent=2))
    summary = out / "summary.json"
    write_text(summary, json.dumps(s, indent=2))
    md = out / "report.md"
    write_text(md, markdown(s, figs))
    index = out / "index.html"
    write_text(index, html_page(s, figs))
    files += [layout, summary, md, index]
    an.files = files
    return files


def _fmt(v: Any, nd: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


def text_summary(s: dict[str, Any]) -> str:
    """The short summary printed by ``fistool analyze log``."""
    lines = [
        f"log        {s['log']}"
        + ("  [unfinished]" if s["unfinished"] else "")
        + (f"  [damaged: {len(s['damaged'])} span(s) lost]" if s.get("damaged") else ""),
        f"run        {s['scenario']} (robot {s['robot']}, controller {s['controller']}, seed {s['seed']})",
        "fell       "
        + (f"yes, at {s['fall_time_s']:.2f} s ({s['fall_reason']})" if s["fell"] else "no"),
        "steps      " + "  ".join(f"{k} {v}" for k, v in s["steps"].items()),
        f"attitude   |roll| p95 {_fmt(s['attitude']['roll_p95_rad'], 3)} max "
        f"{_fmt(s['attitude']['roll_max_rad'], 3)} rad, |pitch| p95 "
        f"{_fmt(s['attitude']['pitch_p95_rad'], 3)} max {_fmt(s['attitude']['pitch_max_rad'], 3)} rad",
    ]
    for r in s["segments"]:
        cot = r["cot"]["abs"]
        lines.append(
            f"segment {r['index']}  {r['start_s']:5.1f}-{r['end_s']:5.1f} s  walk {r['walking_speed_mps']:.2f} m/s  "
            f"speed {_fmt(r['speed_mps'], 2)}  gait {r['gait']} ({r['beats']} beats, {r['strides']} strides)  CoT {_fmt(cot, 2)}"
        )
    for r in s["recoveries"]:
        lines.append(
            f"recovery   {r['kind']} at {r['t_s']:.2f} s: peak error {_fmt(r['peak_velocity_error_mps'], 2)} m/s, "
            f"time {_fmt(r['time_s'], 2)} s, steps {r['steps']}, fell {'yes' if r['fell'] else 'no'}"
        )
    lines += [f"note       {n}" for n in s.get("notes", [])]
    return "\n".join(lines)


def _segment_table(s: dict[str, Any]) -> list[list[str]]:
    legs = list(s["steps"].keys())
    head = [
        "seg",
        "span [s]",
        "walking [m/s]",
        "measured [m/s]",
        "gait",
        "beats",
        "strides",
        "footfall",
        *[f"duty {l}" for l in legs],
        *[f"phase {l}" for l in legs],
        "CoT abs",
        "CoT pos",
        "roll p95 [rad]",
        "pitch p95 [rad]",
    ]
    rows = [head]
    for r in s["segments"]:
        rows.append(
            [
                str(r["index"]),
                f"{r['start_s']:.1f}-{r['end_s']:.1f}",
                _fmt(r["walking_speed_mps"], 2),
                _fmt(r["speed_mps"], 2),
                r["gait"],
                str(r["beats"]),
                str(r["strides"]),
                r["footfall_order"],
                *[_fmt(r["duty_factor"].get(l), 2) for l in legs],
                *[_fmt(r["limb_phase"].get(l), 2) for l in legs],
                _fmt(r["cot"]["abs"], 2),
                _fmt(r["cot"]["positive"], 2),
                _fmt(r["attitude"]["roll_p95_rad"], 3),
                _fmt(r["attitude"]["pitch_p95_rad"], 3),
            ]
        )
    return rows


def _recovery_table(s: dict[str, Any]) -> list[list[str]]:
    rows = [
        [
            "disturbance",
            "t [s]",
            "peak error [m/s]",
            "recovery [s]",
            "steps",
            "peak roll [rad]",
            "peak pitch [rad]",
            "CP excursion [m]",
            "fell",
        ]
    ]
    for r in s["recoveries"]:
        rows.append(
            [
                r["description"],
                _fmt(r["t_s"], 2),
                _fmt(r["peak_velocity_error_mps"], 2),
                _fmt(r["time_s"], 2),
                str(r["steps"]),
                _fmt(r["peak_roll_rad"], 3),
                _fmt(r["peak_pitch_rad"], 3),
                _fmt(r["capture_point_excursion_m"], 3),
                "yes" if r["fell"] else "no",
            ]
        )
    return rows


def _md_table(rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(rows[0]) + " |", "|" + "---|" * len(rows[0])]
    out += ["| " + " | ".join(r) + " |" for r in rows[1:]]
    return "\n".join(out)


def markdown(s: dict[str, Any], figs: dict[str, list[Path]]) -> str:
    parts = [
        f"# {s['scenario']} — {s['robot']}, {s['controller']}",
        "",
        "```",
        text_summary(s),
        "```",
        "",
        "## Segments",
        "",
        _md_table(_segment_table(s)),
        "",
    ]
    if s["recoveries"]:
        parts += ["## Recoveries", "", _md_table(_recovery_table(s)), ""]
    parts += ["## Figures", ""]
    for name, paths in figs.items():
        title, caption = _figure_text(name)
        parts += [f"### {title}", "", f"![{title}]({paths[0].name})", "", caption, ""]
    parts += [
        "",
        "Definitions: `fistool/analysis/gait.py` (gaits), `cot.py`, `recovery.py`; schema of `summary.json`: `docs/summary-schema.md`.",
        "",
    ]
    return "\n".join(parts)


def _html_table(rows: list[list[str]], classes: dict[int, str] | None = None) -> str:
    h = "".join(f"<th>{html.escape(c)}</th>" for c in rows[0])
    body = ""
    for i, r in enumerate(rows[1:]):
        cls = f' class="{classes[i]}"' if classes and i in classes else ""
        body += f"<tr{cls}>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>"
    return f"<table><tr>{h}</tr>{body}</table>"


CSS = "body{font-family:sans-serif;max-width:1200px;margin:2em auto;color:#222}table{border-collapse:collapse;font-size:13px;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 6px}th{background:#f4f4f4}pre{background:#f8f8f8;padding:1em}.pass{background:#e6f4e6}.fail{background:#fbe3e3}img{max-width:100%}"


# Each report figure's title and caption, by file stem.
FIGURES = {
    "gait_diagram": (
        "Gait diagram",
        "Stance (bars) of each leg over time, with the command segments and the gait each is "
        "classed as (as the paper's Fig. 4).",
    ),
    "phase_portraits": (
        "Phase portraits",
        "Each fore foot's x against its diagonal hind foot's, relative to their hips, per "
        "segment (as Fig. 5): a diagonal pair in phase traces a line, out of phase a loop.",
    ),
    "utility": (
        "Leg utility",
        "U (eq. 7) and U* (eq. 6) of every leg, the thresholds U_bar and U*_bar (dotted) and "
        "each leg's U_bar as the attitude term set it; ticks mark swing onsets.",
    ),
    "cot": (
        "Cost of transport",
        "Cost of transport per command segment against its measured speed, labelled with the "
        "segment's gait (as Fig. 7): |work| and positive work over m g distance.",
    ),
    "recovery": (
        "Recovery",
        "|Horizontal velocity error| after each disturbance, m/s, with the recovery band.",
    ),
}


def _figure_text(name: str) -> tuple[str, str]:
    return FIGURES.get(name, (name.replace("_", " ").capitalize(), ""))


def html_page(s: dict[str, Any], figs: dict[str, list[Path]]) -> str:
    imgs = ""
    for name, paths in figs.items():
        data = base64.b64encode(paths[0].read_bytes()).decode()
        title, caption = _figure_text(name)
        imgs += (
            f"<figure><h3>{html.escape(title)}</h3><img alt='{html.escape(title)}' "
            f"src='data:image/png;base64,{data}'/><figcaption>{html.escape(caption)}"
            "</figcaption></figure>"
        )
    rec = f"<h2>Recoveries</h2>{_html_table(_recovery_table(s))}" if s["recoveries"] else ""
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(str(s['scenario']))}</title><style>{CSS}</style></head><body>"
        f"<h1>{html.escape(str(s['scenario']))} — {html.escape(str(s['robot']))}, {html.escape(str(s['controller']))}</h1>"
        f"<pre>{html.escape(text_summary(s))}</pre><h2>Segments</h2>{_html_table(_segment_table(s))}{rec}<h2>Figures</h2>{imgs}"
        "<p>Definitions: fistool/analysis/gait.py, cot.py, recovery.py; summary.json schema: docs/summary-schema.md.</p></body></html>"
    )


def analyze_log(
    path: str | Path,
    out_dir: str | Path | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    figures: bool = True,
) -> Analysis:
    """Analyse a log and write its report folder (default ``reports/<log stem>/``)."""
    for name, v in (("--start", start_s), ("--end", end_s)):
        if v is not None and not (math.isfinite(v) and v >= 0):
            raise ParameterError(name, v, "a simulated time >= 0, in s")
    if start_s is not None and end_s is not None and end_s <= start_s:
        raise LogFormatError(str(path), f"--end ({end_s}) must be after --start ({start_s})")
    an = analyze(path, start_s, end_s)
    out = Path(out_dir) if out_dir is not None else Path("reports") / Path(path).stem
    write_report(an, out, figures)
    return an
