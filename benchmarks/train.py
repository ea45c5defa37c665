"""A real training run timed: env steps per second and where the time goes.

It runs the trainer itself, so it measures what a user's run gets, the fast path against
fp32 (``dextgen bench train`` or ``python -m benchmarks.train``; :func:`bench_train`
describes the fields).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

from policies.fast_update import PRECISIONS
from policies.host import describe
from policies.timing import PHASES

from .common import run_cli

__all__ = ["run_once", "bench_train", "main"]

_LAUNCH = "import sys; from policies.cli import train_main; sys.exit(train_main(sys.argv[1:]))"


def _finite(x: float) -> float:
    return float(x) if math.isfinite(x) else 0.0


def run_once(env_id: str, workers: int, seconds: float, precision: str, config: str | None = None,
             sets: Sequence[str] = (), seed: int = 0) -> dict:
    """One timed training run in a fresh process; returns its fields (see :func:`bench_train`)."""
    with tempfile.TemporaryDirectory(prefix="dextgen-bench-train-") as tmp:
        cmd = [sys.executable, "-c", _LAUNCH, "--workers", str(workers), "--env", env_id, "--seed", str(seed),
               "--out", str(Path(tmp) / "run"), "--no-progress", "--json"]
        if config:
            cmd += ["--config", str(config)]
        for item in ("epochs=1000000", "early_stop_success=null", *sets,
                     f"precision={precision}", f"time_limit_s={seconds}"):
            cmd += ["--set", item]
        t = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        process_s = time.perf_counter() - t
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = "\n".join(proc.stderr.strip().splitlines()[-15:])
        raise RuntimeError(f"bench train: the training run failed (exit {proc.returncode}):\n{tail}")
    summary = json.loads(lines[-1])
    loop_s = float(summary["loop_s"])
    phase_s = {p: _finite(summary["phase_s"].get(p, 0.0)) for p in PHASES}
    total = sum(phase_s.values())
    shares = {p: (v / total if total > 0 else (1.0 if p == "other" else 0.0)) for p, v in phase_s.items()}
    steps = int(summary["loop_env_steps"])
    return {
        "precision": summary["precision"],
        "update_compiled": bool(summary.get("update_compiled", False)),
        "env_steps_per_s": round(_finite(steps / loop_s) if loop_s > 0 else 0.0, 3),
        "env_steps": steps,
        "loop_s": round(_finite(loop_s), 3),
        "process_s": round(process_s, 3),
        "epochs": int(summary["epochs"]),
        "success_rate": round(_finite(summary["success_rate"]), 4),
        "shares": {p: round(v, 4) for p, v in shares.items()},
        "phase_s": {p: round(v, 4) for p, v in phase_s.items()},
    }


def bench_train(env_id: str, workers: int = 1, seconds: float = 60.0, precision: str | None = None,
                config: str | None = None, sets: Sequence[str] = (), seed: int = 0) -> dict:
    """The fast run (``precision`` or ``auto``) and, unless ``precision`` is given, the fp32 one.

    Each run is ``dextgen train`` (through the multi-worker launcher for ``workers > 1``) into a
    temporary run directory, with ``time_limit_s = seconds`` (the epoch in which that time passes
    still runs its test episodes and writes its files), no early stop and as many epochs as the
    time allows; ``config`` and ``sets`` (``KEY=VALUE``) are the trainer's. Fields of a run:
    ``env_steps_per_s`` (training env steps of all workers per second of rank 0's training loop,
    from the end of the set-up to the end of the last epoch's files), ``shares`` (the share of
    that time in each phase of :data:`policies.timing.PHASES`, rank 0's, adding up to 1),
    ``phase_s`` (the seconds), ``precision`` (what the run's ``precision`` resolved to),
    ``update_compiled`` (whether its bf16 update ran as the compiled graph); ``host`` names the
    CPU model, the commit and why the precision resolved as it did. The
    top-level fields are the fast run's; ``fp32`` holds the baseline's and ``speedup`` is
    ``env_steps_per_s / fp32.env_steps_per_s``."""
    if precision is not None and precision not in PRECISIONS:
        raise ValueError(f"--precision: expected one of {', '.join(PRECISIONS)}, got {precision!r}")
    if workers < 1 or seconds <= 0:
        raise ValueError(f"--workers must be >= 1 and --seconds > 0 (got {workers}, {seconds})")
    res = {"env_id": env_id, "workers": workers, "seconds": seconds, "config": config, "sets": list(sets)}
    res.update(run_once(env_id, workers, seconds, precision or "auto", config, sets, seed))
    res["host"] = describe(precision or "auto", res["precision"])  # CPU model, precision path and why
    if precision is None:
        base = run_once(env_id, workers, seconds, "fp32", config, sets, seed)
        res["fp32"] = base
        res["speedup"] = round(res["env_steps_per_s"] / base["env_steps_per_s"], 3) if base["env_steps_per_s"] else 0.0
    return res


def build_parser(prog: str = "dextgen bench train") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="Time a real training run: env steps/s and phase shares.")
    p.add_argument("--env", required=True, help="Gymnasium id, or module:Name-vN")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--seconds", type=float, default=60.0, help="training time per run (the last epoch completes)")
    p.add_argument("--precision", choices=PRECISIONS,
                   help="one run at this precision (default: auto and fp32, compared)")
    p.add_argument("--config", help="YAML config of the runs")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override; repeatable")
    p.add_argument("--seed", type=int, default=0)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(build_parser(), argv, _run, _text)


def _run(args: argparse.Namespace) -> dict:
    return bench_train(args.env, args.workers, args.seconds, args.precision, args.config, args.set, args.seed)


def _text(res: dict) -> str:
    lines = []
    for r in [res] + ([res["fp32"]] if "fp32" in res else []):
        top = ", ".join(f"{k} {v:.0%}" for k, v in sorted(r["shares"].items(), key=lambda kv: -kv[1])[:5])
        lines.append(f"{r['precision']}: {r['env_steps_per_s']:.1f} env steps/s over {r['loop_s']:.1f} s ({top})")
    if "speedup" in res:
        lines.append(f"speedup over fp32: x{res['speedup']:.2f}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
