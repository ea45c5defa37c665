"""An experiment's results: its runs' ``metrics.csv`` read into ``curves.csv``, ``summary.csv``
(each run's milestones) and ``figure.png``.

:func:`read_metrics` reads one run's epochs; :func:`read_curves` every run's;
:func:`milestones` gives each run its first, best and last success and the env steps to the
paper's 0.75 and 0.95; :func:`write_outputs` writes the three files next to the runs
(atomically): success against env steps, the mean over seeds with the min-max band, one panel
per env (with ``figure.threshold`` the curriculum's angle tolerance too). matplotlib is
imported only to draw.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import textwrap
import warnings
from pathlib import Path
from typing import Sequence

import numpy as np

from dextgen_common import atomic_write_bytes, atomic_write_text

from .experiment_file import Arm, Experiment
from .experiment_plan import ArmRun, check_run_folder

__all__ = ["read_metrics", "read_curves", "milestones", "write_outputs", "METRICS_NEEDED", "METRICS_OPTIONAL",
           "CURVE_FIELDS", "SUMMARY_FIELDS", "LEVELS"]

#: the columns of a run's ``metrics.csv`` the runner needs (``dextgen train`` writes more)
METRICS_NEEDED = ("epoch", "env_steps", "success_rate")
#: those it reads where present (NaN where absent or empty)
METRICS_OPTIONAL = ("success_high", "lift_rate", "threshold")


def read_metrics(path: Path) -> list[dict]:
    """The epochs of a run's ``metrics.csv``: :data:`METRICS_NEEDED` (``epoch`` an integer, the
    others numbers) and :data:`METRICS_OPTIONAL`; ``[]`` without the file. A file that is not
    such a table is a one-line ``ValueError`` naming it, the line and the column."""
    if not path.is_file():
        return []
    try:
        with path.open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            rows = []
            for raw in reader:
                if not rows:
                    missing = [c for c in METRICS_NEEDED if c not in (reader.fieldnames or ())]
                    if missing:
                        raise ValueError(f"{path}: no column {', '.join(missing)} (the header is "
                                         f"{','.join(reader.fieldnames or ())})")
                rows.append(_metrics_row(raw, f"{path}: line {reader.line_num}"))
    except (UnicodeDecodeError, csv.Error) as e:
        raise ValueError(f"{path}: not a CSV file of epochs ({e})") from None
    return rows


def _metrics_row(raw: dict, where: str) -> dict:
    """One line of ``metrics.csv`` (``raw``: as ``csv.DictReader`` gives it) as numbers."""
    def cell(key: str) -> str:
        if raw.get(key) is None:  # a short line: fewer cells than the header
            raise ValueError(f"{where}: {key} missing")
        return raw[key]

    def number(key: str) -> float:
        v = cell(key)
        try:
            x = float(v)
        except ValueError:
            raise ValueError(f"{where}: {key} {v!r} is not a number") from None
        if not math.isfinite(x):
            raise ValueError(f"{where}: {key} {v!r} is not a finite number")
        return x

    try:
        epoch = int(cell("epoch"))
    except ValueError:
        raise ValueError(f"{where}: epoch {raw['epoch']!r} is not an integer") from None
    row = {"epoch": epoch, "env_steps": int(number("env_steps")), "success_rate": number("success_rate")}
    for key in METRICS_OPTIONAL:  # empty (or absent: runs before the column, envs without an object height): NaN
        row[key] = math.nan if key not in raw or cell(key) in ("", "nan") else number(key)
    return row


#: the columns of ``curves.csv``
CURVE_FIELDS = ("arm", "seed", "epoch", "env_steps", "success_rate", "success_high", "lift_rate", "threshold")


def read_curves(runs: Sequence[ArmRun]) -> list[dict]:
    """Every epoch of every run that has one: :data:`CURVE_FIELDS` (``success_high`` and
    ``lift_rate`` NaN where the run did not measure them). A folder holding another run is a
    ``ValueError`` (:func:`check_run_folder`), not drawn as this arm's."""
    out = []
    for r in runs:
        if (r.out / "metrics.csv").is_file():
            check_run_folder(r)
        for row in read_metrics(r.out / "metrics.csv"):
            out.append({"arm": r.arm.name, "seed": r.seed, **{k: row[k] for k in CURVE_FIELDS[2:]}})
    return out


#: success levels whose first crossing :func:`milestones` reports (the paper's 0.75 and 0.95)
LEVELS = (0.75, 0.95)
SUMMARY_FIELDS = ("arm", "seed", "epochs", "env_steps", "first_success", "best_success", "final_success",
                  "best_success_high", "final_success_high", "final_lift_rate", *(f"steps_to_{lv}" for lv in LEVELS))


def milestones(rows: Sequence[dict]) -> list[dict]:
    """Per run (arm and seed, in the order of ``rows``, as :func:`read_curves` gives them): its
    epochs and env steps so far, the success of its first epoch (where a pre-trained arm
    starts), its best and its last, and the env steps at the first epoch that reached each of
    :data:`LEVELS` (``None``: not reached)."""
    runs: dict[tuple[str, int], list[dict]] = {}
    for r in rows:
        runs.setdefault((r["arm"], r["seed"]), []).append(r)
    out = []
    for (arm, seed), rs in runs.items():
        rs = sorted(rs, key=lambda r: r["epoch"])
        s = [r["success_rate"] for r in rs]
        high = [r.get("success_high", math.nan) for r in rs]
        measured = [h for h in high if not math.isnan(h)]
        last = rs[-1]
        row = {"arm": arm, "seed": seed, "epochs": last["epoch"], "env_steps": last["env_steps"],
               "first_success": s[0], "best_success": max(s), "final_success": s[-1],
               "best_success_high": max(measured) if measured else None,
               "final_success_high": None if math.isnan(high[-1]) else high[-1],
               "final_lift_rate": None if math.isnan(last.get("lift_rate", math.nan)) else last["lift_rate"]}
        for lv in LEVELS:
            row[f"steps_to_{lv}"] = next((r["env_steps"] for r in rs if r["success_rate"] >= lv), None)
        out.append(row)
    return out


def _band(rows: list[dict], key: str, grid: np.ndarray, carried: set[int] = frozenset()) -> np.ndarray:
    """``(n_seeds, len(grid))``: each seed's ``key`` on the env-step grid; past its last epoch the
    last value is carried on for the seeds in ``carried`` (stopped early: the task was solved),
    NaN for the others (not run that far yet)."""
    by_seed: dict[int, list[dict]] = {}
    for r in rows:
        by_seed.setdefault(r["seed"], []).append(r)
    curves = []
    for seed, rs in by_seed.items():
        x = np.array([r["env_steps"] for r in rs], float)
        y = np.array([r[key] for r in rs], float)
        c = np.interp(grid, x, y, left=np.nan)
        c[grid > x.max()] = y[-1] if seed in carried else np.nan
        curves.append(c)
    return np.array(curves)


#: the colours of arms 11 and on (after matplotlib's default ten)
_MORE_COLOURS = ["black", "darkgoldenrod", "navy", "darkgreen", "darkred", "teal", "indigo", "saddlebrown"]


def _draw_panel(ax, exp: Experiment, arms: Sequence[Arm], rows: list[dict], runs: Sequence[ArmRun], colours) -> None:
    """Success against env steps for ``arms`` on ``ax``: each arm's mean over seeds and its
    min-max band; with ``exp.threshold`` the curriculum tolerance, dashed, on a second axis."""
    ax_t = ax.twinx() if exp.threshold else None
    for arm in arms:
        rs = [r for r in rows if r["arm"] == arm.name]
        if not rs:
            continue
        grid = np.linspace(0, max(r["env_steps"] for r in rs), 200)
        done = {r.seed for r in runs if r.arm.name == arm.name and (r.out / "stopped_early").is_file()}
        s = _band(rs, "success_rate", grid, done)
        colour = next(colours)
        with warnings.catch_warnings():  # grid points before a seed's first epoch are NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            ax.plot(grid, np.nanmean(s, 0), color=colour, label=f"{arm.name} (n={s.shape[0]})")
            ax.fill_between(grid, np.nanmin(s, 0), np.nanmax(s, 0), color=colour, alpha=0.2)
            if any(not math.isnan(r.get("success_high", math.nan)) for r in rs):  # a pusher shows 0 here
                ax.plot(grid, np.nanmean(_band(rs, "success_high", grid, done), 0), color=colour, ls=":", lw=1.2)
            if ax_t is not None:
                ax_t.plot(grid, np.nanmean(_band(rs, "threshold", grid, done), 0), ls="--", color=colour)
    ax.set_xlabel("env steps")
    ax.xaxis.set_major_formatter(lambda x, _pos: f"{x / 1e6:g}M" if x else "0")  # readable at any budget
    ax.set_ylabel("test success (mean, min-max over seeds)\ndotted: high goals")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    # with the tolerance drawn, its line runs along the top from the start: the legend goes below it
    ax.legend(loc="center left" if ax_t is not None else "upper left", fontsize=8)
    if ax_t is not None:
        ax_t.set_ylabel("curriculum tolerance (rad, dashed)")
        ax_t.set_ylim(0, math.pi * 1.05)


def _write_csv(path: Path, fields: Sequence[str], rows: Sequence[dict]) -> None:
    """``rows`` as a CSV file with the columns ``fields`` (``None`` as an empty cell), atomically."""
    table = io.StringIO()
    w = csv.DictWriter(table, list(fields), lineterminator="\n")
    w.writeheader()
    w.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in rows)
    atomic_write_text(path, table.getvalue())


def write_outputs(exp: Experiment, scale: str, runs: Sequence[ArmRun]) -> dict:
    """``curves.csv``, ``summary.csv`` and ``figure.png`` next to the runs (atomically); returns
    their paths and the summary's rows. With no epoch to draw it writes nothing: a
    ``ValueError`` (``--plot-only`` before any run)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_curves(runs)
    base = runs[0].out.parent
    if not rows:
        raise ValueError(f"nothing to draw: no run of experiment {exp.name!r} at scale {scale!r} under {base} has "
                         f"an epoch in its metrics.csv yet (train them first: the same command without --plot-only)")
    _write_csv(base / "curves.csv", CURVE_FIELDS, rows)
    summary = milestones(rows)
    _write_csv(base / "summary.csv", SUMMARY_FIELDS, summary)
    # one panel per env (pre-training: the sphere, then both cylinder arms), each on its own steps
    envs = list(dict.fromkeys(a.env_id for a in exp.arms if any(r["arm"] == a.name for r in rows))) or [exp.arms[0].env_id]
    fig, axes = plt.subplots(1, len(envs), figsize=(7 if len(envs) == 1 else 5.2 * len(envs), 4.2), squeeze=False)
    # one colour per arm, across panels: the default cycle's ten, then dark ones, so no two arms share one
    colours = itertools.cycle(plt.rcParams["axes.prop_cycle"].by_key()["color"] + _MORE_COLOURS)
    for ax, env_id in zip(axes[0], envs):
        _draw_panel(ax, exp, [a for a in exp.arms if a.env_id == env_id], rows, runs, colours)
        if len(envs) > 1:
            ax.set_title(env_id, fontsize=9)
    width_chars = int(13 * fig.get_figwidth())  # a title line that fits the figure at this font size
    fig.suptitle(textwrap.fill(f"{exp.title} ({scale})", width_chars), fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(base / "figure.png", buf.getvalue())
    return {"curves": str(base / "curves.csv"), "summary": str(base / "summary.csv"), "figure": str(base / "figure.png"),
            "epochs_read": len(rows), "milestones": summary}
