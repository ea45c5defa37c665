"""Success against env steps of the parallel-jaw cube runs, with the paper's mark.

    python docs/results/plot_cube.py docs/results/parallel_jaw_cube_s0 [more runs] --out docs/results/parallel_jaw_cube.png [--title T]

The paper (Dext-Gen, CoRL 2022) reaches 0.75 on the parallel-jaw cube within about 20 of its
80k-env-step epochs: the mark at (1.6M, 0.75).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from policies.plot import read_run  # noqa: E402

PAPER_STEPS, PAPER_SUCCESS = 1.6e6, 0.75


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--title", default="DextGen/ParallelJawCube-v2, 2 workers")
    args = p.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for run in args.runs:
        r = read_run(run)
        env = r["label"].split(" ")[1] if " " in r["label"] else ""
        ax.plot(r["env_steps"], r["success"], marker=".", label=f"{run.name}: {env.split(':')[-1]} (seed {r['seed']})")
    ax.axhline(PAPER_SUCCESS, color="grey", lw=0.8, ls=":")
    ax.axvline(PAPER_STEPS, color="grey", lw=0.8, ls=":")
    ax.plot([PAPER_STEPS], [PAPER_SUCCESS], "k*", ms=12, label="paper: 0.75 by 1.6M env steps")
    ax.set_xlabel("env steps")
    ax.set_ylabel("test success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(args.title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp.png")
    fig.savefig(tmp)
    tmp.replace(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
