"""``fistool analyze logs``: several runs side by side (utility vs baseline, thresholds, ...)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from fistool.analysis import figures as fig
from fistool.analysis.render import CSS, fmt, html_table, md_table
from fistool.analysis.report import analyze
from fistool.errors import LogFormatError
from fistool.files import atomic_path, write_text


def compare_rows(summaries: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (log, segment)."""
    rows = []
    for s in summaries:
        for seg in s["segments"] or [{}]:
            rows.append(
                {
                    "log": Path(s["log"]).name,
                    "scenario": s["scenario"],
                    "robot": s["robot"],
                    "controller": s["controller"],
                    "fell": s["fell"],
                    "steps": sum(s["steps"].values()),
                    "segment": seg.get("index"),
                    "walking_mps": seg.get("walking_speed_mps"),
                    "speed_mps": seg.get("speed_mps"),
                    "gait": seg.get("gait"),
                    "beats": seg.get("beats"),
                    "cot_abs": (seg.get("cot") or {}).get("abs"),
                    "roll_p95_rad": (seg.get("attitude") or {}).get("roll_p95_rad"),
                    "recoveries": sum(1 for r in s["recoveries"] if r["recovered"]),
                    "disturbances": len(s["recoveries"]),
                }
            )
    return rows


# Column titles with units, in the order of :func:`compare_rows`.
TITLES = {
    "walking_mps": "walk [m/s]",
    "speed_mps": "speed [m/s]",
    "cot_abs": "CoT",
    "roll_p95_rad": "|roll| p95 [rad]",
}
DIGITS = {"walking_mps": 2, "speed_mps": 3, "cot_abs": 2, "roll_p95_rad": 3}


def comparison_table(df: pd.DataFrame) -> list[list[str]]:
    """Header and rows as text: titles with units, numbers rounded, missing values ``-``."""
    cols = list(df.columns)
    rows = [[TITLES.get(c, c) for c in cols]]
    for r in df.itertuples(index=False):
        cells = []
        for c, v in zip(cols, r, strict=True):
            missing = v is None or (isinstance(v, float) and v != v)
            cells.append("-" if missing else fmt(v, DIGITS.get(c, 2)))
        rows.append(cells)
    return rows


def format_comparison(df: pd.DataFrame) -> str:
    """The comparison as aligned text, as ``fistool analyze logs`` prints it."""
    rows = comparison_table(df)
    w = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w[i]) for i, c in enumerate(r)).rstrip() for r in rows)


def compare_logs(paths: list[str | Path], out_dir: str | Path) -> tuple[pd.DataFrame, list[Path]]:
    """Analyse each log and write a comparison (``comparison.csv``, ``report.md``, ``index.html``,
    ``cot.png``)."""
    if len(paths) < 1:
        raise LogFormatError("analyze logs", "give at least one log")
    summaries = [analyze(p).summary for p in paths]
    rows = compare_rows(summaries)
    df = pd.DataFrame(rows)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "comparison.csv"]
    with atomic_path(files[0]) as tmp:
        df.to_csv(tmp, index=False)
    import matplotlib.pyplot as plt

    f, ax = plt.subplots(figsize=(7, 4))
    for name, g in df.dropna(subset=["cot_abs"]).groupby("log"):
        ax.plot(g["speed_mps"], g["cot_abs"], "o-", label=str(name))
        for _, r in g.iterrows():
            ax.annotate(
                str(r["gait"]),
                (r["speed_mps"], r["cot_abs"]),
                fontsize=7,
                xytext=(3, 3),
                textcoords="offset points",
            )
    ax.set_xlabel("speed over the surface [m/s]")
    ax.set_ylabel("CoT (|work|)")
    ax.legend(fontsize=7)
    f.tight_layout()
    files += fig.save(f, out, "cot")
    table = comparison_table(df)
    write_text(out / "report.md", "# Comparison\n\n" + md_table(table) + "\n\n![cot](cot.png)\n")
    import base64

    img = base64.b64encode((out / "cot.png").read_bytes()).decode()
    write_text(
        out / "index.html",
        f"<!doctype html><html><head><meta charset='utf-8'><title>Comparison</title><style>{CSS}</style></head><body><h1>Comparison</h1>"
        f"{html_table(table)}<img src='data:image/png;base64,{img}'/></body></html>",
    )
    files += [out / "report.md", out / "index.html"]
    return df, files
