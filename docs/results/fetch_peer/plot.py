"""Success against wall-clock minutes on FetchPickAndPlace-v4: our trainer beside SB3's TQC + HER.

    python docs/results/fetch_peer/plot.py docs/results/fetch_peer/ours_s0 docs/results/fetch_peer/sb3_tqc_her_s0 \
        --out docs/results/fetch_peer/figure.png

A folder with ``config.yaml`` is one of our runs (``metrics.csv``: ``wall_s``, ``env_steps``,
``success_rate`` per epoch); one with ``run.json`` is the peer's (``sb3_tqc_her.py``).
Also prints, per run, the env steps and the success at the end and the first minute at 0.5.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path


def read(folder: Path) -> dict:
    """``{"label", "minutes", "steps", "success"}`` of one run folder."""
    with open(folder / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{folder}/metrics.csv has no rows")
    if (folder / "run.json").is_file():
        info = json.loads((folder / "run.json").read_text())
        label = f"SB3 {info['algorithm']} (rl-zoo hyperparameters, {info['threads']} thread, {info['precision']})"
    elif (folder / "config.yaml").is_file():
        import yaml

        cfg = yaml.safe_load((folder / "config.yaml").read_text())
        made = (cfg.get("made_by") or [{}])[-1]
        label = (f"ours: DDPG + HER, {cfg.get('name')} config, {made.get('workers', '?')} worker, "
                 f"{made.get('precision', '?')}")
    else:
        raise SystemExit(f"{folder}: neither run.json (the peer) nor config.yaml (ours)")
    return {"label": label, "minutes": [float(r["wall_s"]) / 60 for r in rows],
            "steps": [int(float(r["env_steps"])) for r in rows], "success": [float(r["success_rate"]) for r in rows]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.8, 4.0), dpi=120)
    for folder in a.runs:
        r = read(folder)
        ax.plot(r["minutes"], r["success"], marker=".", label=r["label"])
        first = next((m for m, s in zip(r["minutes"], r["success"]) if s >= 0.5), None)
        print(json.dumps({"run": str(folder), "minutes": round(r["minutes"][-1], 1), "env_steps": r["steps"][-1],
                          "success": r["success"][-1], "best": max(r["success"]),
                          "minutes_to_0.5": None if first is None else round(first, 1)}))
    ax.set_xlabel("wall-clock minutes (test episodes included)")
    ax.set_ylabel("test success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("FetchPickAndPlace-v4, one core each, side by side", fontsize=9)
    fig.tight_layout()
    fig.savefig(a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
