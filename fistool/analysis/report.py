"""``fistool analyze log``: a log becomes a report folder a person reads and CI can gate on.

Writes ``index.html`` (self-contained, figures embedded), ``report.md``, figures (PNG and SVG),
tables (CSV and parquet), ``foxglove_layout.json`` and ``summary.json`` (schema in
``docs/summary-schema.md``; the fields CI expectations address).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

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
from fistool.analysis.render import foxglove_layout, html_page, markdown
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


Progress = Callable[[str, int, int], None]


def write_report(
    an: Analysis, out_dir: str | Path, figures: bool = True, progress: Progress | None = None
) -> list[Path]:
    """Write the report folder; returns the files written. ``progress(stage, done, total)``
    follows the figures."""
    out = Path(out_dir)
    make_folder(out)
    s = an.summary
    legs = list(s["steps"].keys())
    files: list[Path] = []
    figs: dict[str, list[Path]] = {}
    if figures:
        # matplotlib only when figures are drawn: 0.75 s of every `analyze` without them, and
        # of one whose log turns out unreadable.
        from fistool.analysis import figures as fig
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
        draw = {
            "gait_diagram": lambda: fig.gait_diagram(an.events, legs, segs, t_end, labels),
            "phase_portraits": lambda: (
                fig.phase_portraits(state, segs, labels)
                if {"foot.LH.x_hip", "foot.RF.x_hip"} <= set(state.columns)
                else None
            ),
            "utility": lambda: fig.utility_traces(state, legs, segs, an.thresholds),
            "cot": lambda: fig.cot_by_segment(s["segments"]),
            "recovery": lambda: fig.recovery_plot(
                state, s["recoveries"], RecoveryParams().band_mps
            ),
        }
        for k, (name, make) in enumerate(draw.items()):
            f = make()
            if f is not None:
                figs[name] = fig.save(f, out, name)
                files += figs[name]
            if progress is not None:
                progress("figures", k + 1, len(draw))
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


def analyze_log(
    path: str | Path,
    out_dir: str | Path | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    figures: bool = True,
    progress: Progress | None = None,
) -> Analysis:
    """Analyse a log and write its report folder (default ``reports/<log stem>/``);
    ``progress(stage, done, total)`` follows reading, metrics and figures."""
    for name, v in (("--start", start_s), ("--end", end_s)):
        if v is not None and not (math.isfinite(v) and v >= 0):
            raise ParameterError(name, v, "a simulated time >= 0, in s")
    if start_s is not None and end_s is not None and end_s <= start_s:
        raise LogFormatError(str(path), f"--end ({end_s}) must be after --start ({start_s})")
    if progress is not None:
        progress("reading the log and computing metrics", 0, 1)
    an = analyze(path, start_s, end_s)
    if progress is not None:
        progress("reading the log and computing metrics", 1, 1)
    out = Path(out_dir) if out_dir is not None else Path("reports") / Path(path).stem
    write_report(an, out, figures, progress)
    return an
