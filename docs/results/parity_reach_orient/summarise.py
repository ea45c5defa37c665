"""The bf16/fp32 learning-parity table: each run's metrics.csv at a common env-step budget.

    python docs/results/parity_reach_orient/summarise.py RUN_DIR... --budget 150000 --out summary.jsonl

A run directory is named ``<precision>_s<seed>`` (or pass its metrics.csv's folder).
Printed per run: the curriculum threshold and success at the budget, the mean success of the
last three epochs up to it, the env steps at which the threshold reached its floor, the critic
loss and mean Q there, and whether every Q was finite.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path


def summarise(run: Path, budget: int) -> dict:
    rows = [r for r in csv.DictReader(open(run / "metrics.csv")) if int(r["env_steps"]) <= budget]
    if not rows or int(rows[-1]["env_steps"]) != budget:
        raise SystemExit(f"{run}: no epoch ends at {budget} env steps")
    precision, seed = run.name.rsplit("_s", 1)
    floor = min(float(r["threshold"]) for r in rows)
    at_floor = next(int(r["env_steps"]) for r in rows if float(r["threshold"]) == floor)
    last = rows[-1]
    return {"precision": precision, "seed": int(seed), "env_steps": budget,
            "threshold": round(float(last["threshold"]), 3), "floor_at_env_steps": at_floor,
            "success_last": float(last["success_rate"]),
            "success_last3": round(sum(float(r["success_rate"]) for r in rows[-3:]) / 3, 4),
            "critic_loss": round(float(last["critic_loss"]), 4), "mean_q": round(float(last["mean_q"]), 3),
            "q_finite": all(math.isfinite(float(r["mean_q"])) for r in rows),
            "wall_s": float(last["wall_s"])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--budget", type=int, required=True, help="env steps")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    lines = [json.dumps(summarise(r, a.budget)) for r in a.runs]
    print("\n".join(lines))
    if a.out:
        a.out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
