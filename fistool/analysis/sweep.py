"""A suite's results as data and as maps: ``results.parquet`` and the figures a paper prints.

``results.parquet`` has a row per run: its name, grid, scenario, robot, controller and seed,
one column per grid axis (``axis.NAME``), whether it ran, was reused or failed (``error``), the
wall time, whether its expectations passed, and every metric of its ``summary.json`` flattened
to a column (``fell``, ``steps.LF``, ``segments.1.gait``, ``recoveries.1.recovered``, ...).

From it :func:`sweep_figures` draws, where the axes are there:
- a **push map** per robot and grid: direction x impulse (per kg), the fraction of seeds that
  recovered, one panel per controller side by side, the largest impulse every seed recovered in
  each direction outlined;
- a **gait map**: each segment's treadmill speed x U*_bar, coloured by beats and labelled with
  the gait class, and the **cost of transport** per segment by threshold.

``fistool analyze sweep DIR`` redraws them from ``DIR/results.parquet``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fistool.errors import FistoolError
from fistool.files import atomic_path, make_folder

THRESHOLD_AXIS = "marginal_utility_threshold"  # the paper's U*_bar, as an axis name


def flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """A JSON tree as ``{dotted.path: scalar}`` (list items by index, as expectations read them)."""
    out: dict[str, Any] = {}
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(obj, list | tuple):
        for i, v in enumerate(obj):
            out.update(flatten(v, f"{prefix}.{i}" if prefix else str(i)))
    else:
        out[prefix] = obj
    return out


def push_recovered(summary: dict[str, Any] | None) -> bool | None:
    """Whether a run recovered from every push it had (None: it had none, or did not run)."""
    if not summary:
        return None
    pushes = [r for r in summary.get("recoveries") or [] if r.get("kind") == "push"]
    if not pushes:
        return None
    return not summary.get("fell") and all(bool(r.get("recovered")) for r in pushes)


def results_frame(
    runs: list[dict[str, Any]],
    axes: dict[str, dict[str, Any]],
    grid_of: dict[str, str],
    passed: dict[str, bool],
) -> pd.DataFrame:
    """A row per run (see the module docstring)."""
    rows = []
    for r in runs:
        s = r.get("summary")
        args = r.get("scenario_args") or {}
        row: dict[str, Any] = {
            "name": r["name"],
            "grid": grid_of.get(r["name"], ""),
            "scenario": (s or {}).get("scenario", args.get("name_or_file")),
            "robot": (s or {}).get("robot", args.get("robot")),
            "controller": (s or {}).get("controller", args.get("controller")),
            "seed": (s or {}).get("seed", args.get("seed")),
            "ran": s is not None,
            "reused": bool(r.get("cached")),
            "error": r.get("error"),
            "wall_s": float(r.get("wall_s") or 0.0),
            "passed": passed.get(r["name"], r.get("error") is None),  # no expectations: it ran
            "push_recovered": push_recovered(s),
        }
        for a, v in (axes.get(r["name"]) or {}).items():
            row[f"axis.{a}"] = v
        if s:
            flat = flatten({k: v for k, v in s.items() if k not in ("notes", "warnings", "log")})
            for k, v in flat.items():
                row.setdefault(k, v)
        rows.append(row)
    df = pd.DataFrame(rows)
    for c in df.columns:  # a column parquet can store: one type, or text
        if df[c].dtype == object:
            kinds = {type(v) for v in df[c] if v is not None and not _nan(v)}
            if len(kinds) > 1 and not kinds <= {int, float}:
                df[c] = df[c].map(lambda v: None if v is None or _nan(v) else str(v))
            elif kinds <= {int, float} and kinds:
                df[c] = pd.to_numeric(df[c])
    return df


def _nan(v: Any) -> bool:
    return isinstance(v, float) and math.isnan(v)


def write_results(df: pd.DataFrame, out: Path) -> Path:
    path = out / "results.parquet"
    with atomic_path(path) as tmp:
        df.to_parquet(tmp, index=False)
    return path


def read_results(folder: str | Path) -> pd.DataFrame:
    path = Path(folder)
    if path.is_dir():
        path = path / "results.parquet"
    if not path.is_file():
        raise FistoolError(
            f"{path}: no results.parquet here; give the folder `fistool report SUITE --out DIR` wrote"
        )
    try:
        return pd.read_parquet(path)
    except Exception as err:  # pyarrow's errors have no common base but this
        raise FistoolError(f"{path}: not a readable parquet file ({err})") from err


def push_table(df: pd.DataFrame) -> pd.DataFrame:
    """Per grid, robot, controller, direction and impulse: runs, recovered and their fraction."""
    need = {"axis.direction_deg", "axis.impulse_Ns_per_kg"}
    if not need <= set(df.columns):
        return pd.DataFrame()
    d = df[df["axis.direction_deg"].notna() & df["axis.impulse_Ns_per_kg"].notna()].copy()
    if d.empty:
        return pd.DataFrame()
    d["ok"] = d["push_recovered"].map(lambda v: bool(v) if v is not None and not _nan(v) else False)
    g = d.groupby(
        ["grid", "robot", "controller", "axis.direction_deg", "axis.impulse_Ns_per_kg"],
        dropna=False,
    )["ok"]
    t = g.agg(runs="size", recovered="sum").reset_index()
    t["fraction"] = t["recovered"] / t["runs"]
    return t


def largest_recovered(t: pd.DataFrame) -> pd.DataFrame:
    """Per grid, robot, controller and direction: the largest impulse (N s/kg) that every seed
    recovered from, with every smaller impulse recovered too (0 when the smallest failed)."""
    rows = []
    keys = ["grid", "robot", "controller", "axis.direction_deg"]
    for key, g in t.groupby(keys, dropna=False):
        best = 0.0
        for imp, frac in sorted(zip(g["axis.impulse_Ns_per_kg"], g["fraction"], strict=True)):
            if frac < 1.0:
                break
            best = float(imp)
        rows.append(dict(zip(keys, key, strict=True), largest_Ns_per_kg=best))
    return pd.DataFrame(rows)


def gait_table(df: pd.DataFrame) -> pd.DataFrame:
    """Per run and segment at a treadmill speed: U*_bar, speed, gait, beats and CoT."""
    if f"axis.{THRESHOLD_AXIS}" not in df.columns:
        return pd.DataFrame()
    rows = []
    for _, r in df[df["ran"]].iterrows():
        i = 0
        while f"segments.{i}.gait" in r.index and isinstance(r[f"segments.{i}.gait"], str):
            speed = r.get(f"segments.{i}.walking_speed_mps")
            if speed is not None and not _nan(speed) and speed > 0:
                rows.append(
                    {
                        "grid": r["grid"],
                        "robot": r["robot"],
                        "seed": r["seed"],
                        "threshold": r[f"axis.{THRESHOLD_AXIS}"],
                        "segment": i,
                        "speed_mps": float(speed),
                        "gait": r[f"segments.{i}.gait"],
                        "beats": r.get(f"segments.{i}.beats"),
                        "cot": r.get(f"segments.{i}.cot.abs"),
                    }
                )
            i += 1
    return pd.DataFrame(rows)


def sweep_figures(df: pd.DataFrame, out: Path) -> list[Path]:
    """Draw the push maps and the gait map the results hold into ``out``; the files written."""
    import matplotlib

    matplotlib.use("Agg")
    make_folder(out)
    files: list[Path] = []
    t = push_table(df)
    if not t.empty:
        best = largest_recovered(t)
        for (grid, robot), g in t.groupby(["grid", "robot"], dropna=False):
            files.append(_push_map(g, best, str(grid), str(robot), out))
    gt = gait_table(df)
    if not gt.empty:
        for (grid, robot), g in gt.groupby(["grid", "robot"], dropna=False):
            files.append(_gait_map(g, str(grid), str(robot), out))
    return files


def _slug(text: str) -> str:
    keep = "".join(c if c.isalnum() or c in "-_." else "-" for c in text)
    return keep.strip("-")[:80] or "grid"


def _push_map(t: pd.DataFrame, best: pd.DataFrame, grid: str, robot: str, out: Path) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    ctrls = sorted(t["controller"].dropna().unique())
    dirs = sorted(t["axis.direction_deg"].unique())
    imps = sorted(t["axis.impulse_Ns_per_kg"].unique())
    fig, axes = plt.subplots(
        1, len(ctrls), figsize=(1.0 + 0.55 * len(dirs) * len(ctrls) + 1.2, 3.6), squeeze=False
    )
    im = None
    for ax, c in zip(axes[0], ctrls, strict=True):
        g = t[t["controller"] == c]
        grid_v = np.full((len(imps), len(dirs)), np.nan)
        for _, r in g.iterrows():
            grid_v[imps.index(r["axis.impulse_Ns_per_kg"]), dirs.index(r["axis.direction_deg"])] = (
                r["fraction"]
            )
        im = ax.imshow(grid_v, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
        b = best[(best["grid"] == grid) & (best["robot"] == robot) & (best["controller"] == c)]
        for _, r in b.iterrows():
            if r["largest_Ns_per_kg"] > 0:
                x = dirs.index(r["axis.direction_deg"])
                y = imps.index(r["largest_Ns_per_kg"])
                ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, fill=False, lw=2.2, ec="black"))
        ax.set_xticks(range(len(dirs)), [f"{d:g}" for d in dirs])
        ax.set_yticks(range(len(imps)), [f"{i:g}" for i in imps])
        ax.set_xlabel("push direction [deg] (0 forward, 90 left)")
        ax.set_title(c)
    axes[0][0].set_ylabel("impulse [N s/kg]")
    if im is not None:
        fig.colorbar(im, ax=list(axes[0]), label="fraction of seeds recovered", shrink=0.9)
    fig.suptitle(
        f"{robot}: push recovery ({grid}); outlined: largest impulse every seed recovered", y=1.03
    )
    path = out / f"push-map-{_slug(robot)}-{_slug(grid)}.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    plt.close(fig)
    return path


def _gait_map(g: pd.DataFrame, grid: str, robot: str, out: Path) -> Path:
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    agg = g.groupby(["segment", "threshold"]).agg(
        speed=("speed_mps", "first"),
        beats=("beats", "median"),
        gait=("gait", lambda s: s.mode().iloc[0]),
        cot=("cot", "mean"),
    )
    segs = sorted(g["segment"].unique())
    speed_of = g.groupby("segment")["speed_mps"].first()
    ths = sorted(g["threshold"].unique())
    grid_v = np.full((len(segs), len(ths)), np.nan)
    for (seg, th), r in agg.iterrows():
        grid_v[segs.index(seg), ths.index(th)] = r["beats"]
        ax.text(
            ths.index(th),
            segs.index(seg),
            str(r["gait"]).replace(" ", "\n").replace("-", "-\n"),
            ha="center",
            va="center",
            fontsize=7,
            color="white",
        )
    im = ax.imshow(grid_v, origin="lower", cmap="viridis", aspect="auto", vmin=0, vmax=4)
    ax.set_xticks(range(len(ths)), [f"{t:g}" for t in ths])
    ax.set_yticks(range(len(segs)), [f"{s}: {speed_of[s]:g} m/s" for s in segs])
    ax.set_xlabel("U*_bar (marginal-utility threshold)")
    ax.set_ylabel("segment: treadmill speed")
    fig.colorbar(im, ax=ax, label="beats per stride")
    ax.set_title("gait per segment")
    for seg in segs:
        s = agg.xs(seg, level="segment")
        ax2.plot(s.index, s["cot"], "o-", label=f"segment {seg} ({speed_of[seg]:g} m/s)")
    ax2.set_xlabel("U*_bar")
    ax2.set_ylabel("cost of transport")
    ax2.legend(fontsize=8)
    ax2.set_title("CoT per segment by threshold")
    fig.suptitle(f"{robot}: gait map ({grid})", y=1.02)
    path = out / f"gait-map-{_slug(robot)}-{_slug(grid)}.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    plt.close(fig)
    return path


def sweep_tables_md(df: pd.DataFrame) -> str:
    """The largest recovered impulse per direction, controllers side by side, as Markdown."""
    t = push_table(df)
    if t.empty:
        return ""
    best = largest_recovered(t)
    lines = []
    for (grid, robot), b in best.groupby(["grid", "robot"], dropna=False):
        piv = b.pivot_table(
            index="controller", columns="axis.direction_deg", values="largest_Ns_per_kg"
        )
        cols = [f"{c:g} deg" for c in piv.columns]
        lines.append(f"### {robot}: largest impulse every seed recovered, N s/kg ({grid})\n")
        lines.append("| controller | " + " | ".join(cols) + " |")
        lines.append("|---" * (len(cols) + 1) + "|")
        for ctrl, r in piv.iterrows():
            lines.append(f"| {ctrl} | " + " | ".join(f"{v:g}" for v in r.values) + " |")
        lines.append("")
    return "\n".join(lines)


DUEL_METRICS = ("attitude.roll_p95_rad", "attitude.pitch_p95_rad")


def controller_table(df: pd.DataFrame) -> pd.DataFrame:
    """Controllers side by side on the same runs: per grid, robot and scenario, each
    controller's runs, falls and mean roll/pitch p95 over its seeds, and the ratio of each
    controller's p95 to the first controller's in name order (the baseline, ``baseline-*``,
    sorts first); NaN where that controller did not run the scenario. Empty unless the results
    hold two controllers."""
    have = [m for m in DUEL_METRICS if m in df.columns]
    if "controller" not in df.columns or not have or df["controller"].nunique() < 2:
        return pd.DataFrame()
    d = df[df["ran"]].copy()
    if d.empty:
        return pd.DataFrame()
    d["fell"] = d["fell"].astype(bool) if "fell" in d.columns else False
    g = d.groupby(["grid", "robot", "scenario", "controller"], dropna=False)
    t = g.agg(runs=("name", "size"), falls=("fell", "sum"), **{m: (m, "mean") for m in have})
    t = t.reset_index()
    first = sorted(t["controller"].unique())[0]
    ref = t[t["controller"] == first].set_index(["grid", "robot", "scenario"])
    keys = t.set_index(["grid", "robot", "scenario"]).index
    for m in have:
        base = [ref[m].get(k, np.nan) for k in keys]
        t[f"{m}/first"] = t[m] / np.asarray(base, dtype=float)
    return t


def controller_table_md(df: pd.DataFrame) -> str:
    t = controller_table(df)
    if t.empty:
        return ""
    ctrls = sorted(t["controller"].unique())
    head = ["robot", "scenario"] + [
        f"{c} {what}" for c in ctrls for what in ("falls", "roll p95", "pitch p95")
    ]
    head += [f"{c} / {ctrls[0]} roll, pitch" for c in ctrls[1:]]
    lines = [
        "### Controllers on the same runs (mean over seeds; p95 in rad)\n",
        "| " + " | ".join(head) + " |",
        "|---" * len(head) + "|",
    ]
    for (robot, sc), g in t.groupby(["robot", "scenario"], dropna=False):
        by = {r["controller"]: r for _, r in g.iterrows()}
        cells = [str(robot), str(sc)]
        for c in ctrls:
            r = by.get(c)
            cells += (
                ["-", "-", "-"]
                if r is None
                else [
                    f"{int(r['falls'])}/{int(r['runs'])}",
                    f"{r['attitude.roll_p95_rad']:.3f}",
                    f"{r['attitude.pitch_p95_rad']:.3f}",
                ]
            )
        for c in ctrls[1:]:
            r = by.get(c)
            ratios = (
                None
                if r is None
                else (r["attitude.roll_p95_rad/first"], r["attitude.pitch_p95_rad/first"])
            )
            cells.append(
                "-"
                if ratios is None or not np.isfinite(ratios).all()
                else f"{ratios[0]:.2f}x, {ratios[1]:.2f}x"
            )
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def analyze_sweep(folder: str | Path, out: str | Path | None = None) -> tuple[list[Path], str]:
    """``fistool analyze sweep``: the figures and tables from ``folder/results.parquet``."""
    df = read_results(folder)
    dest = (
        Path(out)
        if out is not None
        else (Path(folder) if Path(folder).is_dir() else Path(folder).parent)
    )
    files = sweep_figures(df, dest)
    md = sweep_tables_md(df) + controller_table_md(df)
    if md:
        p = dest / "tables.md"
        from fistool.files import write_text

        write_text(p, md)
        files.append(p)
    gt = gait_table(df)
    if not gt.empty:
        p = dest / "gait-map.csv"
        with atomic_path(p) as tmp:
            gt.to_csv(tmp, index=False)
        files.append(p)
    return files, md or json.dumps({"runs": len(df), "failed": int(df["error"].notna().sum())})
