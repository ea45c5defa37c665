"""Success curves like the paper's figures: mean ± std over seeds.

``dextgen plot RUN... --out fig.png`` reads each run's ``metrics.csv`` and
``config.yaml``, groups runs that differ only by seed (same config ``name``, env id
and env kwargs; ``--label`` names the groups instead) and draws two panels: success
rate against epochs and against env steps. Runs that stopped early keep their last
success rate for the later epochs. ``--csv`` also writes the aggregated curves.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from collections import OrderedDict
from pathlib import Path
from typing import Sequence

import numpy as np

from .checkpoint import atomic_write_bytes, atomic_write_text
from .jsonout import dumps

__all__ = ["read_run", "group_runs", "aggregate", "plot_runs", "main"]


def read_run(run: str | Path) -> dict:
    """``{"label", "seed", "epoch", "env_steps", "success"}`` from a run directory."""
    run = Path(run)
    path = run / "metrics.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file (is {run} a training run directory?)")
    with path.open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path}: no epochs recorded yet")
    for field in ("epoch", "env_steps", "success_rate"):
        if field not in rows[0]:
            raise ValueError(f"{path}: column {field!r} missing")
    label, seed, host = run.name, None, None
    cfg_path = run / "config.yaml"
    if cfg_path.is_file():
        import yaml

        cfg = yaml.safe_load(cfg_path.read_text()) or {}
        kw = cfg.get("env_kwargs") or {}
        label = f"{cfg.get('name', '?')} {cfg.get('env_id', '?')}" + (f" {json.dumps(kw, sort_keys=True)}" if kw else "")
        seed = cfg.get("seed")
        made_by = cfg.get("made_by") or []
        if made_by and isinstance(made_by[-1], dict):  # the host of its (last) training segment
            host = f"{made_by[-1].get('cpu_model', '?')}, {made_by[-1].get('precision', '?')}"
    return {
        "run": str(run),
        "label": label,
        "seed": seed,
        "host": host,
        "epoch": np.array([int(r["epoch"]) for r in rows]),
        "env_steps": np.array([float(r["env_steps"]) for r in rows]),
        "success": np.array([float(r["success_rate"]) for r in rows]),
        # success on goals above the table (a pusher's is 0); NaN where not measured
        "success_high": np.array([float(r["success_high"]) if r.get("success_high") not in (None, "") else np.nan
                                  for r in rows]),
    }


def group_runs(runs: Sequence[dict], labels: Sequence[str] | None = None) -> "OrderedDict[str, list[dict]]":
    groups: OrderedDict[str, list[dict]] = OrderedDict()
    for i, r in enumerate(runs):
        key = labels[i] if labels else r["label"]
        groups.setdefault(key, []).append(r)
    return groups


def aggregate(runs: Sequence[dict], n_points: int = 100) -> dict:
    """Mean and std over runs, by epoch (last value carried forward) and on an env-step grid."""
    n_ep = max(int(r["epoch"].max()) for r in runs)
    epochs = np.arange(1, n_ep + 1)
    by_epoch = np.stack([np.interp(epochs, r["epoch"], r["success"], right=r["success"][-1]) for r in runs])
    max_steps = max(float(r["env_steps"].max()) for r in runs)
    grid = np.linspace(0.0, max_steps, n_points)
    by_steps = np.stack(
        [np.interp(grid, np.concatenate([[0.0], r["env_steps"]]), np.concatenate([[0.0], r["success"]]),
                   right=r["success"][-1]) for r in runs]
    )
    return {
        "epochs": epochs, "epoch_mean": by_epoch.mean(0), "epoch_std": by_epoch.std(0),
        "steps": grid, "steps_mean": by_steps.mean(0), "steps_std": by_steps.std(0), "n": len(runs),
    }


def plot_runs(run_dirs: Sequence[str | Path], out: str | Path, labels: Sequence[str] | None = None,
              title: str | None = None, csv_out: str | Path | None = None) -> dict:
    """Draw the two panels into ``out`` (atomically); returns ``{label: n_runs}``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [read_run(r) for r in run_dirs]
    if labels and len(labels) != len(runs):
        raise ValueError(f"--label: got {len(labels)} labels for {len(runs)} runs")
    groups = group_runs(runs, labels)
    fig, (ax_e, ax_s) = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    table = io.StringIO()
    w = csv.writer(table, lineterminator="\n")
    w.writerow(["label", "n_runs", "axis", "x", "mean", "std"])
    for label, rs in groups.items():
        agg = aggregate(rs)
        name = f"{label} (n={agg['n']})"
        for ax, x, m, s in ((ax_e, agg["epochs"], agg["epoch_mean"], agg["epoch_std"]),
                            (ax_s, agg["steps"], agg["steps_mean"], agg["steps_std"])):
            (line,) = ax.plot(x, m, label=name)
            ax.fill_between(x, np.clip(m - s, 0, 1), np.clip(m + s, 0, 1), color=line.get_color(), alpha=0.25)
        high = [r for r in rs if np.isfinite(r["success_high"]).any()]
        if high:  # dotted: the high-goal success, the grasp itself
            grid = agg["steps"]
            hs = np.nanmean(np.stack([np.interp(grid, r["env_steps"], np.nan_to_num(r["success_high"]))
                                      for r in high]), 0)
            ax_s.plot(grid, hs, ls=":", color=line.get_color(), label=f"{label}: high goals")
        for x, m, s in zip(agg["epochs"], agg["epoch_mean"], agg["epoch_std"]):
            w.writerow([label, agg["n"], "epoch", int(x), f"{m:.6g}", f"{s:.6g}"])
        for x, m, s in zip(agg["steps"], agg["steps_mean"], agg["steps_std"]):
            w.writerow([label, agg["n"], "env_steps", f"{x:.6g}", f"{m:.6g}", f"{s:.6g}"])
    ax_e.set_xlabel("epoch")
    ax_s.set_xlabel("env steps")
    ax_e.set_ylabel("test success rate")
    for ax in (ax_e, ax_s):
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    ax_e.legend(fontsize=8, loc="lower right")
    if any(ln.get_linestyle() == ":" for ln in ax_s.get_lines()):
        ax_s.legend(fontsize=8, loc="upper left")
    hosts = sorted({r["host"] for r in runs if r["host"]})  # a timing-free figure still names its hosts
    if title or hosts:
        fig.suptitle(" | ".join([title] if title else []) + (("  " if title else "") + "host: " + "; ".join(hosts)
                                                              if hosts else ""), fontsize=9)
    fig.tight_layout()
    out = Path(out)
    buf = io.BytesIO()
    fig.savefig(buf, format=out.suffix.lstrip(".") or "png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(out, buf.getvalue())
    if csv_out is not None:
        atomic_write_text(csv_out, table.getvalue())
    return {k: len(v) for k, v in groups.items()}


def build_parser(prog: str = "dextgen plot") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="Success vs epochs and env steps, mean ± std over seeds.")
    p.add_argument("runs", nargs="+", metavar="RUN", help="run directories")
    p.add_argument("--out", required=True, help="figure file (.png, .pdf, .svg)")
    p.add_argument("--label", action="append", help="one label per run (groups runs with equal labels)")
    p.add_argument("--title")
    p.add_argument("--csv", help="also write the aggregated curves as CSV")
    p.add_argument("--json", action="store_true")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        groups = plot_runs(args.runs, args.out, args.label, args.title, args.csv)
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(dumps({"out": args.out, "csv": args.csv, "groups": groups}))
    else:
        print(f"wrote {args.out}" + (f" and {args.csv}" if args.csv else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
