"""Time to a grasp: env steps to 0.75 / 0.9 from each run, times seconds per env step from a quiet
``dextgen bench train`` of the same config on each host kind, gives the wall-clock to a grasp.

    python docs/results/time_to_grasp/analyse.py

Reads the runs and bench files listed in RUNS / BENCH below, writes ``table.md``, ``table.json``
and ``figure.png`` beside this file (one panel per host kind, success against wall-clock minutes,
one line per config), and prints the table.
"""

from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS.parents[1]))

from policies.checkpoint import atomic_write_bytes, atomic_write_text  # noqa: E402

#: config label -> the quiet 60 s bench of it on the AMD EPYC host (no native bf16), this session
BENCH_AMD = {"batch 2048 (paper)": "bench_b2048.json", "batch 1024": "bench_b1024.json",
             "batch 512": "bench_b512.json", "batch 256": "bench_b256.json"}
#: the AMD EPYC Zen 5 host (family 26, AVX-512 BF16: native bf16), session of 2026-12-23: its bench of
#: each config in the precision `auto` takes there (bf16); the fp32 benches beside them for reference
BENCH_ZEN5 = {"batch 2048 (paper)": "bench_zen5_b2048_bf16.json", "batch 512": "bench_zen5_b512_bf16.json"}
BENCH_ZEN5_FP32 = {"batch 2048 (paper)": "bench_zen5_b2048_fp32.json", "batch 512": "bench_zen5_b512_fp32.json"}
#: the Intel host (AMX-BF16): the paper config's bf16 bench, docs/results/bench_train.jsonl row 1
INTEL_PAPER_STEPS_PER_S = 901.518
#: runs: (config label, seed, folder of metrics.csv, host kind the run itself ran on)
RUNS = [("batch 2048 (paper)", 0, RESULTS / "parallel_jaw_cube_s0", "intel"),
        ("batch 2048 (paper)", 1, RESULTS / "parallel_jaw_cube_s1", "intel"),
        ("batch 512", 0, HERE / "cube_b512_s0", "amd"),
        ("batch 256", 0, HERE / "cube_b256_s0", "amd"),
        ("batch 512", 1, HERE / "cube_b512_s1", "zen5"),
        ("batch 512 + grasped starts", 0, HERE / "cube_gs_b512_s0", "zen5"),
        ("batch 512 + grasped starts", 1, HERE / "cube_gs_b512_s1", "zen5")]
#: the grasped starts' resets (a scripted grasp) cost rollout time that the training env steps do not
#: count. This session's quiet Zen 5 pair (2026-12-24; batch 512 with and without start_grasped 0.5,
#: fp32) gives that cost per env step; on the Zen 3 host it is scaled by the two hosts' rollout time
#: per env step (batch 512 fp32 benches) and added to batch 512's seconds a step there: an estimate.
PAIR_ZEN5_FP32 = ("bench_zen5_b512_plain_fp32.json", "bench_zen5_b512_grasped_fp32.json")
GRASPED = "batch 512 + grasped starts"
LEVELS = (0.75, 0.9)


def _rows(folder: Path) -> list[dict]:
    with (folder / "metrics.csv").open() as f:
        return [{k: float(v) if v not in ("", None) else None for k, v in r.items()} for r in csv.DictReader(f)]


def _rate(bench_file: str) -> tuple[float, float]:
    """(training env steps per second, test + checkpoint seconds per epoch) of a bench run."""
    b = json.loads((HERE / bench_file).read_text())
    ph = b["phase_s"]
    extra = ph["test"] + ph["checkpoint"]
    return b["env_steps"] / (b["loop_s"] - extra), extra / max(1, b["epochs"])


def _rollout_per_step(bench_file: str) -> float:
    """Seconds of rollout per training env step in a bench run."""
    b = json.loads((HERE / bench_file).read_text())
    return b["phase_s"]["rollout"] / b["env_steps"]


def _grasped_on_zen3(rates: dict) -> tuple[float, float] | None:
    """The estimated (train env steps/s, test s/epoch) of batch 512 with grasped starts on the Zen 3
    host: batch 512's there plus the grasped starts' extra rollout time a step (Zen 5 pair, scaled)."""
    if "batch 512" not in rates or not all((HERE / f).is_file() for f in PAIR_ZEN5_FP32):
        return None
    plain, grasped = (_rollout_per_step(f) for f in PAIR_ZEN5_FP32)
    scale = _rollout_per_step(BENCH_AMD["batch 512"]) / plain
    r, extra = rates["batch 512"]
    return 1.0 / (1.0 / r + (grasped - plain) * scale), extra


def main() -> int:
    rates = {k: _rate(v) for k, v in BENCH_AMD.items() if (HERE / v).is_file()}
    est = _grasped_on_zen3(rates)
    if est is not None:
        rates[GRASPED] = est
    zen5 = {k: _rate(v) for k, v in BENCH_ZEN5.items() if (HERE / v).is_file()}
    table, curves = [], []
    for label, seed, folder, ran_on in RUNS:
        if not (folder / "metrics.csv").is_file():
            continue
        rows = _rows(folder)
        steps = [r["env_steps"] for r in rows]
        succ = [r["success_rate"] for r in rows]
        to = {lv: next((s for s, v in zip(steps, succ) if v >= lv), None) for lv in LEVELS}
        entry = {"config": label, "seed": seed, "ran_on": ran_on, "epochs": len(rows), "last_env_steps": steps[-1],
                 "best": max(succ), "last": succ[-1],
                 "last_success_high": rows[-1].get("success_high"), "last_lift_rate": rows[-1].get("lift_rate")}
        for host, host_rates in (("amd", rates), ("zen5", zen5)):  # run env steps x that host's bench
            if label not in host_rates:
                continue
            r, extra = host_rates[label]
            minutes = [(s / r + (i + 1) * extra) / 60 for i, s in enumerate(steps)]
            entry[f"{host}_env_steps_per_s"] = round(r, 1)
            curves.append((host, label, seed, minutes, succ))
            for lv in LEVELS:
                entry[f"{host}_min_to_{lv}"] = (round(minutes[steps.index(to[lv])], 1) if to[lv] else None)
        if ran_on in ("intel", "zen5"):  # the run's own clock on the host it ran on
            own = [r["wall_s"] / 60 for r in rows]
            key = "intel_min_to" if ran_on == "intel" else "zen5_own_min_to"
            curves.append((ran_on, label + " (its own clock)" if ran_on == "zen5" else label, seed, own, succ))
            for lv in LEVELS:
                entry[f"{key}_{lv}"] = (round(own[steps.index(to[lv])], 1) if to[lv] else None)
        for lv in LEVELS:
            entry[f"env_steps_to_{lv}"] = to[lv]
        table.append(entry)

    cols = ["config", "seed", "env_steps_to_0.75", "env_steps_to_0.9", "amd_env_steps_per_s", "amd_min_to_0.75",
            "amd_min_to_0.9", "zen5_env_steps_per_s", "zen5_min_to_0.75", "zen5_min_to_0.9", "zen5_own_min_to_0.75",
            "zen5_own_min_to_0.9", "intel_min_to_0.75", "intel_min_to_0.9", "best", "last", "last_env_steps",
            "last_success_high", "last_lift_rate"]
    fmt = lambda v: "-" if v is None else (f"{v:.3f}" if isinstance(v, float) and v < 1.5 else str(v))  # noqa: E731
    md = io.StringIO()
    md.write("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n")
    for e in table:
        md.write("| " + " | ".join(fmt(e.get(c)) for c in cols) + " |\n")
    atomic_write_text(HERE / "table.md", md.getvalue())
    atomic_write_text(HERE / "table.json", json.dumps({"bench_amd": {k: {"train_env_steps_per_s": round(v[0], 1),
                                                                        "test_s_per_epoch": round(v[1], 2)}
                                                                    for k, v in rates.items()},
                                                       "bench_zen5_bf16": {k: {"train_env_steps_per_s": round(v[0], 1),
                                                                               "test_s_per_epoch": round(v[1], 2)}
                                                                           for k, v in zen5.items()},
                                                       "bench_zen5_fp32": {k: {"train_env_steps_per_s":
                                                                               round(_rate(v)[0], 1)}
                                                                           for k, v in BENCH_ZEN5_FP32.items()
                                                                           if (HERE / v).is_file()},
                                                       "intel_paper_env_steps_per_s": INTEL_PAPER_STEPS_PER_S,
                                                       "runs": table}, indent=1) + "\n")
    print(md.getvalue())

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4), sharey=True)
    titles = {"amd": "AMD EPYC, no native bf16 (fp32): run env steps x bench s/step;\n"
                     "grasped starts: batch 512's plus their resets' cost (estimated)",
              "zen5": "AMD EPYC Zen 5, AVX-512 BF16 (bf16): run env steps x bench s/step;\n"
                      "the runs that trained there: their own clocks",
              "intel": "Intel with AMX-BF16 (bf16): the run's own clock"}
    colours = {}
    for ax, host in zip(axes, ("amd", "zen5", "intel")):
        for h, label, seed, minutes, succ in curves:
            if h != host:
                continue
            c = colours.setdefault(label, f"C{len(colours)}")
            ax.plot(minutes, succ, color=c, ls="-" if seed == 0 else "--", label=f"{label}, seed {seed}")
        for lv in LEVELS:
            ax.axhline(lv, color="0.8", lw=0.8, zorder=0)
        ax.axvline(45 if host == "amd" else 20, color="k", lw=0.8, ls=":", label="target for 0.75")
        ax.set_title(titles[host], fontsize=9)
        ax.set_xlabel("wall-clock minutes, 2 workers")
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel("test success, DextGen/ParallelJawCube-v2")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write_bytes(HERE / "figure.png", buf.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())
