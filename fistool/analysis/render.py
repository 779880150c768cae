"""Rendering of an analysed run: the text printed by ``fistool analyze log``, Markdown, the
self-contained HTML page, and the Foxglove layout. Pure functions of a summary (and figure
files); the metrics themselves are computed in :mod:`fistool.analysis.report`, so a suite's or
a comparison's report reuses these without reaching into the analysis."""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any, NamedTuple


def fmt(v: Any, nd: int = 3) -> str:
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
        f"attitude   |roll| p95 {fmt(s['attitude']['roll_p95_rad'], 3)} max "
        f"{fmt(s['attitude']['roll_max_rad'], 3)} rad, |pitch| p95 "
        f"{fmt(s['attitude']['pitch_p95_rad'], 3)} max {fmt(s['attitude']['pitch_max_rad'], 3)} rad",
    ]
    for r in s["segments"]:
        cot = r["cot"]["abs"]
        lines.append(
            f"segment {r['index']}  {r['start_s']:5.1f}-{r['end_s']:5.1f} s  walk {r['walking_speed_mps']:.2f} m/s  "
            f"speed {fmt(r['speed_mps'], 2)}  gait {r['gait']} ({r['beats']} beats, {r['strides']} strides)  CoT {fmt(cot, 2)}"
        )
    for r in s["recoveries"]:
        lines.append(
            f"recovery   {r['kind']} at {r['t_s']:.2f} s: peak error {fmt(r['peak_velocity_error_mps'], 2)} m/s, "
            f"time {fmt(r['time_s'], 2)} s, steps {r['steps']}, fell {'yes' if r['fell'] else 'no'}"
        )
    lines += [f"note       {n}" for n in s.get("notes", [])]
    return "\n".join(lines)


def segment_table(s: dict[str, Any]) -> list[list[str]]:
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
                fmt(r["walking_speed_mps"], 2),
                fmt(r["speed_mps"], 2),
                r["gait"],
                str(r["beats"]),
                str(r["strides"]),
                r["footfall_order"],
                *[fmt(r["duty_factor"].get(l), 2) for l in legs],
                *[fmt(r["limb_phase"].get(l), 2) for l in legs],
                fmt(r["cot"]["abs"], 2),
                fmt(r["cot"]["positive"], 2),
                fmt(r["attitude"]["roll_p95_rad"], 3),
                fmt(r["attitude"]["pitch_p95_rad"], 3),
            ]
        )
    return rows


def recovery_table(s: dict[str, Any]) -> list[list[str]]:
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
                fmt(r["t_s"], 2),
                fmt(r["peak_velocity_error_mps"], 2),
                fmt(r["time_s"], 2),
                str(r["steps"]),
                fmt(r["peak_roll_rad"], 3),
                fmt(r["peak_pitch_rad"], 3),
                fmt(r["capture_point_excursion_m"], 3),
                "yes" if r["fell"] else "no",
            ]
        )
    return rows


class Link(NamedTuple):
    """A table cell that links to ``href`` (a path relative to the page)."""

    text: str
    href: str

    def __str__(self) -> str:
        return self.text


Cell = str | Link


def _md_cell(c: Cell) -> str:
    return f"[{c.text}]({c.href})" if isinstance(c, Link) else c


def _html_cell(c: Cell) -> str:
    if isinstance(c, Link):
        return f"<a href='{html.escape(c.href, quote=True)}'>{html.escape(c.text)}</a>"
    return html.escape(c)


def md_table(rows: list[list[Cell]]) -> str:
    out = ["| " + " | ".join(map(_md_cell, rows[0])) + " |", "|" + "---|" * len(rows[0])]
    out += ["| " + " | ".join(map(_md_cell, r)) + " |" for r in rows[1:]]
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
        md_table(segment_table(s)),
        "",
    ]
    if s["recoveries"]:
        parts += ["## Recoveries", "", md_table(recovery_table(s)), ""]
    parts += ["## Figures", ""]
    for name, paths in figs.items():
        title, caption = figure_text(name)
        parts += [f"### {title}", "", f"![{title}]({paths[0].name})", "", caption, ""]
    parts += [
        "",
        "Definitions: `fistool/analysis/gait.py` (gaits), `cot.py`, `recovery.py`; schema of `summary.json`: `docs/summary-schema.md`.",
        "",
    ]
    return "\n".join(parts)


def html_table(rows: list[list[Cell]], classes: dict[int, str] | None = None) -> str:
    h = "".join(f"<th>{_html_cell(c)}</th>" for c in rows[0])
    body = ""
    for i, r in enumerate(rows[1:]):
        cls = f' class="{classes[i]}"' if classes and i in classes else ""
        body += f"<tr{cls}>" + "".join(f"<td>{_html_cell(c)}</td>" for c in r) + "</tr>"
    return f"<table><tr>{h}</tr>{body}</table>"


CSS = "body{font-family:sans-serif;max-width:1200px;margin:2em auto;color:#222}table{border-collapse:collapse;font-size:13px;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 6px}th{background:#f4f4f4}pre{background:#f8f8f8;padding:1em;white-space:pre-wrap;overflow-wrap:anywhere}.pass{background:#e6f4e6}.fail{background:#fbe3e3}img{max-width:100%}"


# Each report figure's title and caption, by file stem.
FIGURES = {
    "gait_diagram": (
        "Gait diagram",
        "Stance (bars) of each leg over time, with the command segments and the gait each is "
        "classed as (as the paper's Fig. 4).",
    ),
    "phase_portraits": (
        "Phase portraits",
        "Each fore foot's x against its diagonal hind foot's, relative to their hips: a row per "
        "diagonal pair, a column per segment, one scale throughout (as Fig. 5). A pair in phase "
        "traces a line, out of phase a loop.",
    ),
    "utility": (
        "Leg utility",
        "U (eq. 7) and U* (eq. 6) of every leg, the thresholds U_bar and U*_bar (dotted) and "
        "each leg's U_bar as the attitude term set it; ticks mark swing onsets.",
    ),
    "cot": (
        "Cost of transport",
        "Cost of transport of each command segment over its measured span (after the 1 s "
        "settling), lettered A, B, ... and named by its gait and measured speed, above the "
        "speed asked over the surface (as Fig. 7): |work| and positive work over m g distance.",
    ),
    "recovery": (
        "Recovery",
        "|Horizontal velocity error| after each disturbance, m/s, with the recovery band.",
    ),
}


def figure_text(name: str) -> tuple[str, str]:
    return FIGURES.get(name, (name.replace("_", " ").capitalize(), ""))


def html_page(s: dict[str, Any], figs: dict[str, list[Path]]) -> str:
    imgs = ""
    for name, paths in figs.items():
        data = base64.b64encode(paths[0].read_bytes()).decode()
        title, caption = figure_text(name)
        imgs += (
            f"<figure><h3>{html.escape(title)}</h3><img alt='{html.escape(title)}' "
            f"src='data:image/png;base64,{data}'/><figcaption>{html.escape(caption)}"
            "</figcaption></figure>"
        )
    rec = f"<h2>Recoveries</h2>{html_table(recovery_table(s))}" if s["recoveries"] else ""
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(str(s['scenario']))}</title><style>{CSS}</style></head><body>"
        f"<h1>{html.escape(str(s['scenario']))} — {html.escape(str(s['robot']))}, {html.escape(str(s['controller']))}</h1>"
        f"<pre>{html.escape(text_summary(s))}</pre><h2>Segments</h2>{html_table(segment_table(s))}{rec}<h2>Figures</h2>{imgs}"
        "<p>Definitions: fistool/analysis/gait.py, cot.py, recovery.py; summary.json schema: docs/summary-schema.md.</p></body></html>"
    )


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
