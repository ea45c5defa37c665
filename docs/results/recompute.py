"""Recompute the numbers the write-ups quote from the committed run files, and check them.

    python docs/results/recompute.py           # prints every check; exit 1 naming each mismatch
    python docs/results/recompute.py --json    # one JSON object: checks, mismatches
    python docs/results/recompute.py --root DIR   # check a copy of the repository instead

The files under docs/results/ are the truth; a doc number that disagrees with its file is a
mismatch. A number is tied to its file in one of two ways.

1. A markdown table of a quantity against env steps has a marker just above it:

       <!-- recompute: steps in the first column
       "7 eigengrasps" = experiments/eigengrasps_reduced/eigengrasps_7_s0
       "20 joints" = experiments/eigengrasps_reduced/full_joints_s0
       -->

   Each line names a column by its header (with `steps in the header row`: a row by its
   first cell; a header that starts with the label is enough when only one does) and the run
   folder whose metrics.csv it shows, relative to docs/results/, with `:column` for another
   column than success_rate. In every cell of that column the first number is checked against
   the run at the row's env steps (the nearest epoch within the rounding of the row's label,
   "2.36M" = 2.355M to 2.365M), a following `at X` (X a number or π) against the run's
   `threshold` there, and a following `(1.12M)` moves the cell to those env steps. Cells
   without a number ("—", empty) are skipped, and so is a row whose first cell starts with a
   `skip = ...` line's text. `"label" = run_a / run_b` checks cells written "x / y", x against
   run_a and y against run_b. The table starts on the first non-blank line below the marker.

2. Every other number is a line of CLAIMS below: the doc, an exact piece of its text with each
   checked number in braces, and one quantity per brace (a run's success at some env steps, its
   best, a JSON field, a line of a text file, ...).

Each experiment's summary.csv, which the write-ups name for the milestones, is checked against
its runs' metrics.csv as well.

A doc number matches when it equals the recomputed value rounded to the doc's digits: "0.04"
stands for anything in [0.035, 0.045], "1.28M" for 1.275M to 1.285M, "57 %" for 0.565 to 0.575,
"π" for 3.14159..., "five" for 4.5 to 5.5. A quote that is no longer in its doc, a marker with
no table below it and a table against env steps without a marker are mismatches too: editing
a number's text means editing its line here, and a new table of a run gets its marker.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent

# ---------------------------------------------------------------- numbers in the docs ------

WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve")


@dataclass(frozen=True)
class DocNumber:
    text: str
    value: float
    tolerance: float  # half a unit of the last digit written, in the value's unit


def parse_number(text: str) -> DocNumber:
    t = text.strip()
    if t in WORDS:  # "about five times": a whole number
        return DocNumber(t, float(WORDS.index(t)), 0.5)
    if t == "π":
        return DocNumber(t, math.pi, 0.005)
    scale = 1.0
    core = t
    if core.endswith("%"):
        scale, core = 0.01, core[:-1].strip()
    elif core.endswith("M"):
        scale, core = 1e6, core[:-1]
    elif core.endswith("k"):
        scale, core = 1e3, core[:-1]
    decimals = len(core.split(".")[1]) if "." in core else 0
    return DocNumber(t, float(core) * scale, 0.5 * 10.0 ** -decimals * scale)


def matches(doc: DocNumber, value: float | None) -> bool:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return False
    return abs(doc.value - value) <= doc.tolerance * (1 + 1e-9) + 1e-12


# ---------------------------------------------------------------- the files ------

_CACHE: dict[Path, object] = {}


def _metrics(root: Path, run: str) -> list[dict[str, float]]:
    path = root / "docs/results" / run / "metrics.csv"
    if path not in _CACHE:
        with path.open(newline="") as f:
            rows = []
            for row in csv.DictReader(f):
                rows.append({k: (float(v) if v not in ("", None) else math.nan) for k, v in row.items()})
        _CACHE[path] = rows
    return _CACHE[path]  # type: ignore[return-value]


def row_at(rows: list[dict[str, float]], steps: float, tolerance: float = 0.0) -> dict[str, float]:
    best = min(rows, key=lambda r: abs(r["env_steps"] - steps))
    if abs(best["env_steps"] - steps) > tolerance + 1e-6:
        raise LookupError(f"no epoch at {steps:.0f} env steps (nearest {best['env_steps']:.0f})")
    return best


@dataclass(frozen=True)
class Quantity:
    """A number recomputed from a file: what it is (for the report) and how to get it."""

    what: str
    get: Callable[[Path], float]


class Run:
    """A committed run folder under docs/results/ (its metrics.csv)."""

    def __init__(self, path: str):
        self.path = path

    def _q(self, what: str, fn: Callable[[list[dict[str, float]]], float]) -> Quantity:
        return Quantity(f"{self.path}/metrics.csv: {what}", lambda root: fn(_metrics(root, self.path)))

    def at(self, steps: float, col: str = "success_rate") -> Quantity:
        return self._q(f"{col} at {steps:.0f}", lambda rows: row_at(rows, steps)[col])

    def best(self, col: str = "success_rate") -> Quantity:
        return self._q(f"best {col}", lambda rows: max(r[col] for r in rows))

    def best_steps(self, col: str = "success_rate") -> Quantity:
        def fn(rows):
            top = max(r[col] for r in rows)
            return next(r["env_steps"] for r in rows if r[col] == top)
        return self._q(f"env steps of the (first) best {col}", fn)

    def final(self, col: str = "success_rate") -> Quantity:
        return self._q(f"last epoch's {col}", lambda rows: rows[-1][col])

    def final_steps(self) -> Quantity:
        return self._q("last epoch's env steps", lambda rows: rows[-1]["env_steps"])

    def first_reach(self, level: float, col: str = "success_rate") -> Quantity:
        def fn(rows):
            return next(r["env_steps"] for r in rows if r[col] >= level)
        return self._q(f"env steps of the first epoch with {col} >= {level}", fn)

    def value_first_reach(self, level: float, col: str = "success_rate") -> Quantity:
        def fn(rows):
            return next(r[col] for r in rows if r[col] >= level)
        return self._q(f"{col} of the first epoch with {col} >= {level}", fn)

    def min_threshold(self) -> Quantity:
        return self._q("smallest threshold", lambda rows: min(r["threshold"] for r in rows))

    def steps_min_threshold(self) -> Quantity:
        def fn(rows):
            low = min(r["threshold"] for r in rows)
            return next(r["env_steps"] for r in rows if r["threshold"] == low)
        return self._q("env steps of the first epoch at the smallest threshold", fn)

    def wall_min(self) -> Quantity:
        return self._q("wall_s of the last epoch / 60", lambda rows: rows[-1]["wall_s"] / 60)

    def span(self, first: float, last: float, stat: str, col: str = "success_rate") -> Quantity:
        """min or max of a column over the epochs from `first` to `last` env steps (both included)."""
        def fn(rows):
            vals = [r[col] for r in rows if first - 1e-6 <= r["env_steps"] <= last + 1e-6]
            return {"min": min, "max": max}[stat](vals)
        return self._q(f"{stat} of {col} from {first:.0f} to {last:.0f}", fn)

    def wall_min_at(self, steps: float) -> Quantity:
        return self._q(f"wall_s at {steps:.0f} / 60", lambda rows: row_at(rows, steps)["wall_s"] / 60)


def ratio(num: Quantity, den: Quantity) -> Quantity:
    return Quantity(f"({num.what}) / ({den.what})", lambda root: num.get(root) / den.get(root))


def json_field(path: str, key: str, scale: float = 1.0) -> Quantity:
    """A field of a JSON file (one object), relative to docs/results/."""
    def fn(root):
        return float(json.loads((root / "docs/results" / path).read_text())[key]) * scale
    return Quantity(f"{path}: {key}" + (f" x {scale:g}" if scale != 1 else ""), fn)


def jsonl_field(path: str, where: dict, key: str, scale: float = 1.0, line: int = 0) -> Quantity:
    """A field of the `line`-th line of a JSON-lines file whose fields equal `where`."""
    def fn(root):
        rows = [json.loads(s) for s in (root / "docs/results" / path).read_text().splitlines() if s.strip()]
        hits = [r for r in rows if all(r.get(k) == v for k, v in where.items())]
        return float(hits[line][key]) * scale
    sel = ", ".join(f"{k}={v}" for k, v in where.items())
    return Quantity(f"{path} [{sel}]#{line}: {key}", fn)



def pair_diag(pattern: str, scale: float = 1.0) -> Quantity:
    """A number of the pair's saved diagnose_cube.py output (``diagnosis.txt``)."""
    return text_match("experiments/exploration_reduced/grasped_start_demos_bc_s0/diagnosis.txt", pattern, scale)


def text_match(path: str, pattern: str, scale: float = 1.0) -> Quantity:
    """The first group of the first match of a regex in a text file (a tool's saved output)."""
    def fn(root):
        m = re.search(pattern, (root / "docs/results" / path).read_text(), re.S)
        if not m:
            raise LookupError(f"{pattern!r} not in {path}")
        return float(m.group(1)) * scale
    return Quantity(f"{path}: /{pattern}/", fn)



# ---------------------------------------------------------------- the runs ------

CUBE_S0 = Run("parallel_jaw_cube_s0")
CUBE_S1 = Run("parallel_jaw_cube_s1")
REACH = Run("parallel_jaw_reach_s0")
FETCH = Run("fetch_pick_and_place_s0")
B512 = Run("time_to_grasp/cube_b512_s0")
B256 = Run("time_to_grasp/cube_b256_s0")
B512_S1 = Run("time_to_grasp/cube_b512_s1")
E = "experiments/"
OR6_0 = Run(E + "orientation_reduced/6d_s0")
OR6_1 = Run(E + "orientation_reduced/6d_s1")
ORE_0 = Run(E + "orientation_reduced/euler_s0")
ORE_1 = Run(E + "orientation_reduced/euler_s1")
ANY6 = Run(E + "orientation_reduced_anyyaw/6d_s0")
ANYE = Run(E + "orientation_reduced_anyyaw/euler_s0")
BSPH = Run(E + "pretraining_reduced/sphere_s0")
BSPH_G = Run(E + "pretraining_reduced/sphere_grasped_s0")
PJ_SPH = Run(E + "pretraining_parallel_jaw_reduced/sphere_s0")
PJ_PRE = Run(E + "pretraining_parallel_jaw_reduced/pretrained_s0")
PJ_SCR = Run(E + "pretraining_parallel_jaw_reduced/scratch_s0")
EIG7 = Run(E + "eigengrasps_reduced/eigengrasps_7_s0")
JOINTS = Run(E + "eigengrasps_reduced/full_joints_s0")
MESH = Run(E + "shadow_mesh_reduced/eigengrasps_7_s0")
PAIR = Run(E + "exploration_reduced/grasped_start_demos_bc_s0")
PAIR_EVAL = E + "exploration_reduced/grasped_start_demos_bc_s0/eval_200.json"
PAIR1_EVAL = E + "exploration_reduced/grasped_start_demos_bc_s1/eval_200.json"
GS_DIR = "time_to_grasp/"
GS_S0 = Run(GS_DIR + "cube_gs_b512_s0")
GS_S1 = Run(GS_DIR + "cube_gs_b512_s1")
COSINE = Run(E + "exploration_reduced/grasped_start_demos_bc_gentle_cosine_s0")
COSINE_DIR = E + "exploration_reduced/grasped_start_demos_bc_gentle_cosine_s0/"
COSINE1 = Run(E + "exploration_reduced/grasped_start_demos_bc_gentle_cosine_s1")
COSINE1_DIR = E + "exploration_reduced/grasped_start_demos_bc_gentle_cosine_s1/"
GENTLE_EVAL = E + "exploration_reduced/grasped_start_demos_bc_gentle_s0/eval_200.json"
GENTLE1_EVAL = E + "exploration_reduced/grasped_start_demos_bc_gentle_s1/eval_200.json"
DIAG = E + "pretraining_reduced/diagnosis.txt"
PROBE = E + "orientation_reduced_anyyaw/goal_probe.jsonl"
PROBE_RUN = "/work/runs/experiments/orientation/reduced/"  # where the probe found the runs then
TRANSFER = E + "pretraining_parallel_jaw_reduced/transfer_eval.jsonl"
TTG = "time_to_grasp/table.json"
PG = E + "pretraining_grasp_reduced/"


DIAG_COLUMNS = ("success", "low", "high", "lifted", "closest", "facing")


def diag(run: str, flag: str, what: str) -> Quantity:
    """A number of diagnose_cube.py's output for `run` (with `flag`: '', '--explore', '--scripted')."""
    head = re.escape(f"diagnose_cube.py docs/results/experiments/{run} --episodes 100 {flag}".rstrip())
    pattern = {
        "success": r"success ([\d.]+)",
        "low": r"low ([\d.]+)",
        "high": r"high ([\d.]+)",
        "lifted": r"lifted ([\d.]+)",
        "closest": r"median ([\d.]+) m",
        "facing": r"facing down at the end, median ([\d.]+) deg",
    }[what]
    return text_match(DIAG, head + r"\s*\n[^$]*?" + pattern)


def ttg(config: str, seed: int, key: str, scale: float = 1.0) -> Quantity:
    def fn(root):
        runs = json.loads((root / "docs/results" / TTG).read_text())["runs"]
        row = next(r for r in runs if r["config"] == config and r["seed"] == seed)
        return float(row[key]) * scale
    return Quantity(f"{TTG} runs[{config}, seed {seed}]: {key}", fn)


def ttg_bench(config: str, key: str) -> Quantity:
    def fn(root):
        return float(json.loads((root / "docs/results" / TTG).read_text())["bench_amd"][config][key])
    return Quantity(f"{TTG} bench_amd[{config}]: {key}", fn)


def bench_json(path: str, key: str, scale: float = 1.0) -> Quantity:
    return json_field(path, key, scale)


def parity(precision: str, seed: int, key: str, scale: float = 1.0) -> Quantity:
    """A field of the bf16/fp32 parity runs' summary (parity_reach_orient/summary.jsonl)."""
    return jsonl_field("parity_reach_orient/summary.jsonl", {"precision": precision, "seed": seed}, key, scale)


def jsonl_failures(env_id: str, kind: str) -> Quantity:
    """How many of the scripted episodes failed this way (bench_scripted_env.jsonl)."""
    def fn(root):
        rows = [json.loads(s) for s in (root / "docs/results/bench_scripted_env.jsonl").read_text().splitlines() if s]
        return float(next(r for r in rows if r["env_id"] == env_id)["failures"][kind])
    return Quantity(f"bench_scripted_env.jsonl [{env_id}]: failures {kind}", fn)


def bench_share(batch: int) -> Quantity:
    """The update's share of a bench run: its forward, backward and optimiser phases."""
    path = f"time_to_grasp/bench_b{batch}.json"

    def fn(root):
        shares = json.loads((root / "docs/results" / path).read_text())["shares"]
        return shares["update_forward"] + shares["update_backward"] + shares["optimizer"]
    return Quantity(f"{path}: shares update_forward + update_backward + optimizer", fn)


# ---------------------------------------------------------------- the claims ------

README = "README.md"
PAPER = "docs/results/paper.md"
EXPLORATION = "docs/results/exploration.md"
TIME = "docs/results/time_to_grasp/README.md"
RESULTS = "docs/results/README.md"


@dataclass(frozen=True)
class Claim:
    doc: str
    quote: str  # exact text of the doc, each checked number in {braces}
    quantities: tuple[Quantity, ...]


def claim(doc: str, quote: str, *quantities: Quantity) -> Claim:
    return Claim(doc, quote, quantities)


BENCH = "bench_train.jsonl"
COMPILED_6 = [  # the six compiled-bf16 runs of the trainer's defaults, sessions 24 and 25
    "session24-issue", "session24-final1", "session24-final2",
    "session25-final1", "session25-final2", "session25-final3",
]


def bench_compiled(stat: str, key: str) -> Quantity:
    def fn(root):
        rows = [json.loads(s) for s in (root / "docs/results" / BENCH).read_text().splitlines() if s.strip()]
        vals = []
        for r in rows:
            if r.get("pair") in COMPILED_6:
                if key == "speedup":  # written in the note ("speedup 2.103"), not a field
                    vals.append(float(re.search(r"speedup ([\d.]+)", r["note"]).group(1)))
                else:
                    vals.append(float(r[key]))
        return {"min": min, "max": max, "mean": lambda v: sum(v) / len(v)}[stat](vals)
    return Quantity(f"{BENCH} pairs {COMPILED_6}: {stat} of {key}", fn)


def grasped_row(seed: int, text: str) -> Claim:
    """A row of time_to_grasp/README.md's grasped-start table: env steps to 0.75 and 0.9, the
    minutes to them (Zen 5 own clock, Zen 3 estimate), the end, and the 200-episode eval."""
    run, label = Run(f"{GS_DIR}cube_gs_b512_s{seed}"), "batch 512 + grasped starts"
    ev = f"{GS_DIR}cube_gs_b512_s{seed}/eval_200.json"
    minutes = [ttg(label, seed, f"{host}_min_to_{lv}") for host in ("zen5_own", "amd") for lv in (0.75, 0.9)]
    return claim(TIME, text, run.first_reach(0.75), run.first_reach(0.9), *minutes, run.final(), run.final_steps(),
                 run.wall_min(), *(json_field(ev, k) for k in ("success_rate", "success_high", "lift_rate")))


CLAIMS: list[Claim] = [
    # ---- README.md, the results section
    claim(README, "**{0.83} at 1.6M env steps** (paper: 0.75)", CUBE_S0.at(1.6e6)),
    claim(README, "(paper: 0.75); {0.96} at {1.92M}; {0.985} over 200 eval episodes",
          CUBE_S0.final(), CUBE_S0.final_steps(), json_field("parallel_jaw_cube_s0/eval_200.json", "success_rate")),
    claim(README, "| the same, seed 1 | {0.54} at 1.6M, 0.75 at {1.84M} |",
          CUBE_S1.at(1.6e6), CUBE_S1.first_reach(0.75)),
    claim(README, "**{0.90}, high goals {0.90} at {2.32M} env steps** (the target 0.9 / 0.75); 200 eval episodes on "
                  "the plain task: that epoch's `policy_best.pt` {0.875} / {0.84}, the final policy {0.84} / {0.84}, "
                  "lifted in {52.5 %};",
          COSINE.best(), COSINE.best("success_high"), COSINE.best_steps(),
          json_field(COSINE_DIR + "eval_200_best.json", "success_rate"),
          json_field(COSINE_DIR + "eval_200_best.json", "success_high"),
          json_field(COSINE_DIR + "eval_200.json", "success_rate"), json_field(COSINE_DIR + "eval_200.json", "success_high"),
          json_field(COSINE_DIR + "eval_200.json", "lift_rate")),
    claim(README, "seed 1: best test epoch {0.88} / {0.83}, 200 episodes {0.845} / {0.79}; the same without the lowered "
                  "rate {0.71} / {0.63} (seed 1: {0.61} / {0.45})",
          COSINE1.best(), Run(COSINE1_DIR[:-1]).at(2.24e6, "success_high"),
          json_field(COSINE1_DIR + "eval_200.json", "success_rate"), json_field(COSINE1_DIR + "eval_200.json", "success_high"),
          json_field(GENTLE_EVAL, "success_rate"), json_field(GENTLE_EVAL, "success_high"),
          json_field(GENTLE1_EVAL, "success_rate"), json_field(GENTLE1_EVAL, "success_high")),
    claim(README, "(seed 1: best epoch {0.74} / {0.64} at {2.08M}, 200 episodes {0.60} / {0.40})",
          Run(E + "eigengrasps_grasp_reduced/eigengrasps_7_gentle_s1").best(),
          Run(E + "eigengrasps_grasp_reduced/eigengrasps_7_gentle_s1").best("success_high"),
          Run(E + "eigengrasps_grasp_reduced/eigengrasps_7_gentle_s1").best_steps(),
          json_field(E + "eigengrasps_grasp_reduced/eigengrasps_7_gentle_s1/eval_200.json", "success_rate"),
          json_field(E + "eigengrasps_grasp_reduced/eigengrasps_7_gentle_s1/eval_200.json", "success_high")),
    claim(README, "0.75 after **{9.8} and {7.2} min** of their own clocks ({1.12M} and {0.96M} env steps), "
                  "{0.96} after {12.2} and {10.3} min (early stops); 200 eval episodes {0.915} and {0.955}, high "
                  "goals {0.93} and {0.98}; without native bf16 about {22} and {19} min (estimated)",
          ttg("batch 512 + grasped starts", 0, "zen5_own_min_to_0.75"), ttg("batch 512 + grasped starts", 1, "zen5_own_min_to_0.75"),
          GS_S0.first_reach(0.75), GS_S1.first_reach(0.75), GS_S0.final(), GS_S0.wall_min(), GS_S1.wall_min(),
          json_field(GS_DIR + "cube_gs_b512_s0/eval_200.json", "success_rate"),
          json_field(GS_DIR + "cube_gs_b512_s1/eval_200.json", "success_rate"),
          json_field(GS_DIR + "cube_gs_b512_s0/eval_200.json", "success_high"),
          json_field(GS_DIR + "cube_gs_b512_s1/eval_200.json", "success_high"),
          ttg("batch 512 + grasped starts", 0, "amd_min_to_0.75"), ttg("batch 512 + grasped starts", 1, "amd_min_to_0.75")),
    claim(README, "the cube reached\n0.75 in {9.8} and {7.2} minutes by its own clock (seeds 0 and 1; {0.96} after {12.2} and "
                  "{10.3}), without\nnative bf16 in {22} and {19} (estimated)",
          ttg("batch 512 + grasped starts", 0, "zen5_own_min_to_0.75"), ttg("batch 512 + grasped starts", 1, "zen5_own_min_to_0.75"), GS_S1.final(),
          GS_S0.wall_min(), GS_S1.wall_min(), ttg("batch 512 + grasped starts", 0, "amd_min_to_0.75"), ttg("batch 512 + grasped starts", 1, "amd_min_to_0.75")),
    claim(README, "(the paper's recipe: high goals {0.00} at 4.8M;", diag("pretraining_reduced/sphere_s0", "", "high")),
    claim(README, "`configs/small_machine.yaml` (batch 512): **{42} min** ({2.36M} env steps at {954}/s); the "
                  "paper's config: {83} min ({1.6M} at {325}/s); batch 256: a pusher at {1.92M}",
          ttg("batch 512", 0, "amd_min_to_0.75"), B512.first_reach(0.75), ttg_bench("batch 512", "train_env_steps_per_s"),
          ttg("batch 2048 (paper)", 0, "amd_min_to_0.75"), CUBE_S0.first_reach(0.75),
          ttg_bench("batch 2048 (paper)", "train_env_steps_per_s"), B256.final_steps()),
    claim(README, "the cube reached 0.75 in {42} minutes (seed 0; seed 1: 39),\nagainst {83} for the paper's config",
          ttg("batch 512", 0, "amd_min_to_0.75"), ttg("batch 2048 (paper)", 0, "amd_min_to_0.75")),
    claim(README, "(seed 0; seed 1: {39}),", ttg("batch 512", 1, "amd_min_to_0.75")),
    claim(README, "AVX-512 BF16 seed 1 trained there\nreached {0.79} in {21} minutes and {0.91} in {26} by its own clock (the "
                  "paper's config: {34} minutes to\n0.75",
          B512_S1.value_first_reach(0.75), ttg("batch 512", 1, "zen5_own_min_to_0.75"), B512_S1.value_first_reach(0.9),
          ttg("batch 512", 1, "zen5_own_min_to_0.9"), ttg("batch 2048 (paper)", 0, "zen5_min_to_0.75")),
    claim(README, "| 0.79 at {2.16M} env steps after **{20.6} min** of its own clock, {0.91} at {2.64M} after {26.0}, "
                  "{0.97} at {2.96M} ({29.5} min) |",
          B512_S1.first_reach(0.75), ttg("batch 512", 1, "zen5_own_min_to_0.75"), B512_S1.value_first_reach(0.9),
          B512_S1.first_reach(0.9), ttg("batch 512", 1, "zen5_own_min_to_0.9"), B512_S1.final(),
          B512_S1.final_steps(), B512_S1.wall_min()),
    claim(README, "`configs/parallel_jaw_cube.yaml` took {43} minutes",
          ttg("batch 2048 (paper)", 0, "intel_min_to_0.75")),
    claim(README, "| {0.70} at {1.04M} env steps |", FETCH.final(), FETCH.final_steps()),
    claim(README, "| {1.00} at epoch 2 ({4000} env steps) |", REACH.at(4000), REACH.first_reach(1.0)),
    claim(README, "the lifting sphere policy on the cylinder: {0.53} untrained; pre-trained {0.66} after the first cylinder "
                  "epoch, from scratch {0.000}; level at 0.8M ({0.565} and {0.62} over 200 episodes)",
          json_field(PG + "sphere_s0/eval_cylinder_200.json", "success_rate"), Run(PG + "pretrained_s0").at(8e4),
          Run(PG + "scratch_s0").at(8e4), json_field(PG + "pretrained_s0/eval_200.json", "success_rate"),
          json_field(PG + "scratch_s0/eval_200.json", "success_rate")),
    claim(README, "cube {100 %}, Barrett sphere {100 %}, Shadow sphere {87 %}",
          jsonl_field("bench_scripted_env.jsonl", {"env_id": "DextGen/ParallelJawCube-v2"}, "success_rate"),
          jsonl_field("bench_scripted_env.jsonl", {"env_id": "DextGen/BarrettSphere-v2"}, "success_rate"),
          jsonl_field("bench_scripted_env.jsonl", {"env_id": "DextGen/ShadowSphere-v2"}, "success_rate")),
    claim(README, "6D s0: {0.775} at tolerance π after {2.8M} env steps, then the curriculum down to {0.34} rad by "
                  "{4.72M} ({0.61} there at 4.8M)",
          OR6_0.value_first_reach(0.75), OR6_0.first_reach(0.75), OR6_0.min_threshold(), OR6_0.steps_min_threshold(),
          OR6_0.at(4.8e6)),
    claim(README, "6D s1: {0.76} at π after {3.28M}, down to {0.42} rad by {4.56M} ({0.74} there at 4.8M)",
          OR6_1.value_first_reach(0.75), OR6_1.first_reach(0.75), OR6_1.min_threshold(), OR6_1.steps_min_threshold(),
          OR6_1.at(4.8e6)),
    claim(README, "Euler s0: {0.81} at π after {3.84M}, down to {1.29} rad by {4.64M}",
          ORE_0.value_first_reach(0.75), ORE_0.first_reach(0.75), ORE_0.min_threshold(), ORE_0.steps_min_threshold()),
    claim(README, "Euler s1: {0.76} at π after {3.36M}, down to {2.01} rad by {4.56M}",
          ORE_1.value_first_reach(0.75), ORE_1.first_reach(0.75), ORE_1.min_threshold(), ORE_1.steps_min_threshold()),
    claim(README, "(the BarrettHand sphere: {0.45} at 3.2M, a plateau to 4.8M, {0.38} there",
          BSPH.at(3.2e6), BSPH.final()),
    claim(README, "with half of the training episodes starting grasped, {0.475} at {1.12M}, lifting)",
          BSPH_G.final(), BSPH_G.final_steps()),
    claim(README, "| sphere {0.56} at 1.6M; on the cylinder, pre-trained {0.375} after the first epoch, 0.75 after "
                  "{1.28M} env steps, {0.90} at {2.4M}; from scratch {0.000} after the first epoch, 0.75 after "
                  "{4.08M}, {0.92} at best |",
          PJ_SPH.at(1.6e6), PJ_PRE.at(80e3), PJ_PRE.first_reach(0.75), PJ_PRE.final(), PJ_PRE.final_steps(),
          PJ_SCR.at(80e3), PJ_SCR.first_reach(0.75), PJ_SCR.best()),
    claim(README, "| 7 human eigengrasps {0.43} (best {0.51}), 20 joints {0.04}; with grasped starts",
          EIG7.at(1.6e6), EIG7.best(), JOINTS.at(1.6e6)),
    claim(README, "| {0.18} (best {0.21} at {2.24M}), still rising; tolerance still π |",
          MESH.final(), MESH.best(), MESH.best_steps()),
    claim(README, "{902} env steps/s with the bf16 update, {386} with fp32 ({2.34}×, the cube config)",
          jsonl_field(BENCH, {"config": "configs/parallel_jaw_cube.yaml", "precision": "bf16"}, "env_steps_per_s"),
          ratio(jsonl_field(BENCH, {"config": "configs/parallel_jaw_cube.yaml", "precision": "bf16"}, "env_steps_per_s"),
                jsonl_field(BENCH, {"config": "configs/parallel_jaw_cube.yaml", "precision": "bf16"}, "speedup")),
          jsonl_field(BENCH, {"config": "configs/parallel_jaw_cube.yaml", "precision": "bf16"}, "speedup")),
    claim(README, "on the trainer's defaults {474}–{605} with the compiled bf16 update (six runs in two sessions, "
                  "mean {544}), {2.10}–{2.66}× fp32 in the same run",
          bench_compiled("min", "env_steps_per_s"), bench_compiled("max", "env_steps_per_s"),
          bench_compiled("mean", "env_steps_per_s"), bench_compiled("min", "speedup"), bench_compiled("max", "speedup")),
    claim(README, "success {0.996} / {0.996} and {0.992} / {1.000}",
          jsonl_field("parity_reach_orient/summary.jsonl", {"precision": "bf16", "seed": 0}, "success_last3"),
          jsonl_field("parity_reach_orient/summary.jsonl", {"precision": "fp32", "seed": 0}, "success_last3"),
          jsonl_field("parity_reach_orient/summary.jsonl", {"precision": "bf16", "seed": 1}, "success_last3"),
          jsonl_field("parity_reach_orient/summary.jsonl", {"precision": "fp32", "seed": 1}, "success_last3")),
    claim(README, "mink: {12} µs (parallel jaw), {18} µs (Shadow); Pink: {46} µs, {87} µs",
          jsonl_field("bench_ik.jsonl", {"hand": "parallel_jaw"}, "step_us_median"),
          jsonl_field("bench_ik.jsonl", {"hand": "shadow"}, "step_us_median"),
          jsonl_field("bench_ik_pink.jsonl", {"hand": "parallel_jaw"}, "step_us_median"),
          jsonl_field("bench_ik_pink.jsonl", {"hand": "shadow"}, "step_us_median")),

    # ---- paper.md, the claims table
    claim(PAPER, "| 6D, seed 0: {0.775} at π after {2.8M} env steps, then the curriculum down to {0.34} rad by "
                 "{4.72M} ({0.61} there at 4.8M).",
          OR6_0.value_first_reach(0.75), OR6_0.first_reach(0.75), OR6_0.min_threshold(), OR6_0.steps_min_threshold(),
          OR6_0.at(4.8e6)),
    claim(PAPER, "6D, seed 1: {0.76} at π after {3.28M}, down to {0.42} rad by {4.56M} ({0.74} there at 4.8M).",
          OR6_1.value_first_reach(0.75), OR6_1.first_reach(0.75), OR6_1.min_threshold(), OR6_1.steps_min_threshold(),
          OR6_1.at(4.8e6)),
    claim(PAPER, "Euler, seed 0: {0.81} at π after {3.84M}, then the curriculum down to {1.29} rad by {4.64M} "
                 "({0.49} there at 4.8M).",
          ORE_0.value_first_reach(0.75), ORE_0.first_reach(0.75), ORE_0.min_threshold(), ORE_0.steps_min_threshold(),
          ORE_0.at(4.8e6)),
    claim(PAPER, "Euler, seed 1: {0.76} at π after {3.36M}, down to {2.01} rad by {4.56M} ({0.63} there at 4.8M).",
          ORE_1.value_first_reach(0.75), ORE_1.first_reach(0.75), ORE_1.min_threshold(), ORE_1.steps_min_threshold(),
          ORE_1.at(4.8e6)),
    claim(PAPER, "| 4.8M, seeds 0 and 1 ({91.5}–{154} min of wall time per arm and seed) |",
          Quantity("the least of the four orientation runs' wall_s / 60",
                   lambda root: min(r.wall_min().get(root) for r in (OR6_0, OR6_1, ORE_0, ORE_1))),
          Quantity("the most of the four orientation runs' wall_s / 60",
                   lambda root: max(r.wall_min().get(root) for r in (OR6_0, OR6_1, ORE_0, ORE_1)))),
    claim(PAPER, "First runs (any start yaw) at 1.6M: 6D {0.19}, Euler {0.13} |", ANY6.at(1.6e6), ANYE.at(1.6e6)),
    claim(PAPER, "BarrettHand: the sphere {0.45} after {3.2M}, then a plateau ({0.38} at 4.8M, best {0.49}): a "
                 "push-only policy ({0.80} of the goals on the table, {0.00} of those above it)",
          BSPH.at(3.2e6), BSPH.first_reach(0.45), BSPH.final(), BSPH.best(),
          diag("pretraining_reduced/sphere_s0", "", "low"), diag("pretraining_reduced/sphere_s0", "", "high")),
    claim(PAPER, "(`start_grasped`, test episodes unchanged) {0.475} after {1.12M}, lifting ({0.60} of the high goals)",
          BSPH_G.final(), BSPH_G.final_steps(), diag("pretraining_reduced/sphere_grasped_s0", "", "high")),
    claim(PAPER, "Parallel jaw, seed 0: the sphere {0.56} after 1.6M; on the cylinder the pre-trained arm scores "
                 "{0.235} before any cylinder training (200 episodes), {0.375} after its first epoch, reaches 0.75 "
                 "after {1.28M} env steps and {0.90} at {2.4M}; from scratch {0.000} after the first epoch, 0.75 "
                 "after {4.08M}, {0.92} at best ({4.64M})",
          PJ_SPH.at(1.6e6), jsonl_field(TRANSFER, {"env_id": "DextGen/ParallelJawCylinder-v2"}, "success_rate"),
          PJ_PRE.at(80e3), PJ_PRE.first_reach(0.75), PJ_PRE.final(), PJ_PRE.final_steps(),
          PJ_SCR.at(80e3), PJ_SCR.first_reach(0.75), PJ_SCR.best(), PJ_SCR.best_steps()),
    claim(PAPER, "Barrett: sphere {4.8M}; sphere with grasped starts {1.12M} of 1.6M. Parallel jaw: sphere {1.6M}, "
                 "the cylinder arms 0.8M each, run on to {2.4M} (pre-trained) and {4.8M} (scratch)",
          BSPH.final_steps(), BSPH_G.final_steps(), PJ_SPH.final_steps(), PJ_PRE.final_steps(), PJ_SCR.final_steps()),
    claim(PAPER, "the pre-trained arm starts higher ({0.375} against {0.000}) and reaches 0.75 after {1.28M} env "
                 "steps against {4.08M} from scratch ({3.2} times fewer",
          PJ_PRE.at(80e3), PJ_SCR.at(80e3), PJ_PRE.first_reach(0.75), PJ_SCR.first_reach(0.75),
          ratio(PJ_SCR.first_reach(0.75), PJ_PRE.first_reach(0.75))),
    claim(PAPER, "seed 0 at 1.6M env steps: 7 eigengrasps {0.43} (best {0.51} at {1.36M}), 20 joints {0.04} (its "
                 "best) | 1.6M, seed 0 ({62} and {46} min of wall time)",
          EIG7.at(1.6e6), EIG7.best(), EIG7.best_steps(), JOINTS.at(1.6e6), EIG7.wall_min(), JOINTS.wall_min()),
    claim(PAPER, "seed 0 at 2.4M env steps: {0.18} (best {0.21} at {2.24M}), still rising; the tolerance still at π "
                 "| 2.4M, seed 0 ({51} min of wall time)",
          MESH.final(), MESH.best(), MESH.best_steps(), MESH.wall_min()),
    # ---- paper.md, prose and the tables that are not against env steps
    claim(PAPER, "stopped at the session's end after {960k} env steps, {0.34} there)",
          Run(E + "orient_const_goal_s0").final_steps(), Run(E + "orient_const_goal_s0").final()),
    claim(PAPER, "| 6D | {0.157} | {0.123} |",
          jsonl_field(PROBE, {"run": PROBE_RUN + "6d_s0"}, "success_sampled_goal_orientation"),
          jsonl_field(PROBE, {"run": PROBE_RUN + "6d_s0"}, "success_goal_orientation_is_cube_start")),
    claim(PAPER, "| Euler | {0.080} | {0.063} |",
          jsonl_field(PROBE, {"run": PROBE_RUN + "euler_s0"}, "success_sampled_goal_orientation"),
          jsonl_field(PROBE, {"run": PROBE_RUN + "euler_s0"}, "success_goal_orientation_is_cube_start")),
    claim(PAPER, "| learned, 4.8M, greedy | {0.48} | {0.80} | **{0.00}** | {0.01} | {0.083} m | {40}° |",
          *(diag("pretraining_reduced/sphere_s0", "", w) for w in DIAG_COLUMNS)),
    claim(PAPER, "| learned, with the rollouts' exploration noise | {0.20} | {0.33} | {0.00} | {0.14} | {0.088} m | "
                 "{40}° |",
          *(diag("pretraining_reduced/sphere_s0", "--explore", w) for w in DIAG_COLUMNS)),
    claim(PAPER, "| scripted grasp through the same env | {1.00} | {1.00} | {1.00} | {1.00} | {0.047} m | {0}° |",
          *(diag("pretraining_reduced/sphere_s0", "--scripted", w) for w in DIAG_COLUMNS)),
    claim(PAPER, "(plain task, 100 episodes): success {0.57}, high goals\n**{0.60}** (the plain run: {0.00}), low "
                 "goals {0.55}, the sphere lifted in {48 %} of the episodes\n({0.01})",
          diag("pretraining_reduced/sphere_grasped_s0", "", "success"), diag("pretraining_reduced/sphere_grasped_s0", "", "high"),
          diag("pretraining_reduced/sphere_s0", "", "high"), diag("pretraining_reduced/sphere_grasped_s0", "", "low"),
          diag("pretraining_reduced/sphere_grasped_s0", "", "lifted"), diag("pretraining_reduced/sphere_s0", "", "lifted")),
    claim(PAPER, "(`transfer_eval.jsonl`, with the same policy on the sphere for comparison, {0.43} there)",
          jsonl_field(TRANSFER, {"env_id": "DextGen/ParallelJawSphere-v2"}, "success_rate")),
    claim(PAPER, "| 0 (the sphere policy, before any cylinder training) | — | **{0.235}** (200 episodes) | — |",
          jsonl_field(TRANSFER, {"env_id": "DextGen/ParallelJawCylinder-v2"}, "success_rate")),
    claim(PAPER, "Wall time by `metrics.csv`: {24.9} min for the sphere, {19.3} and {18.5} min for the cylinder "
                 "arms\n(to 1.2M).",
          PJ_SPH.wall_min(), PJ_PRE.wall_min_at(1.2e6), PJ_SCR.wall_min_at(1.2e6)),
    claim(PAPER, "Wall time by `metrics.csv`: {38.3} min for the pre-trained arm (to 2.4M) and {77.3} min for "
                 "the\nscratch arm (to 4.8M).",
          PJ_PRE.wall_min(), PJ_SCR.wall_min()),

    claim(PAPER, "(60 epochs,\n{128} min of wall time by `metrics.csv`; stopped once at 4.48M and resumed)",
             ORE_0.wall_min()),
    claim(PAPER, "the full 4.8M budget, {91.5} min of wall time by its `metrics.csv`:", OR6_1.wall_min()),
    claim(PAPER, "the full 4.8M budget, {154} min of wall time by its\n`metrics.csv`", ORE_1.wall_min()),
    claim(PAPER, "resumed at 3.6M; {95.6} min of wall time in all by its `metrics.csv`)", OR6_0.wall_min()),
    claim(PAPER, "Session 23, 2 workers, the cube config, {30.8} min of wall time by its `metrics.csv`",
             BSPH.wall_min_at(1.6e6)),
    claim(PAPER, "resumed at 1.6M onto the compiled bf16 update; {59.3} min of wall time in\nall by its `metrics.csv`",
          BSPH.wall_min_at(3.2e6)),
    claim(PAPER, "resumed at 3.2M; {74.4} min of wall time in all by its `metrics.csv`)", BSPH.wall_min()),
    claim(PAPER, "Seed 0, stopped by the session's clock after {14}\nepochs ({1.12M} env steps of its 1.6M budget; "
                 "{112.9} min of wall time",
          BSPH_G.final("epoch"), BSPH_G.final_steps(), BSPH_G.wall_min()),
    claim(PAPER, "steps per arm (10 epochs of 80k; {34} and {29} min of wall time",
             EIG7.wall_min_at(8e5), JOINTS.wall_min_at(8e5)),
    claim(PAPER, "resumed both at 800k; {62} and {46} min of wall time in all by their `metrics.csv`)",
          EIG7.wall_min(), JOINTS.wall_min()),
    claim(PAPER, "Session 25, {17.5} min of wall\ntime by its `metrics.csv`", MESH.wall_min_at(8e5)),
    claim(PAPER, "at 0.8M; {50.9} min of wall time in all by its `metrics.csv`)", MESH.wall_min()),
    claim(PAPER, "still rising steeply\n({0.23}, {0.31}, {0.41} over the last three epochs)",
          OR6_0.at(1.44e6), OR6_0.at(1.52e6), OR6_0.at(1.6e6)),

    claim(PAPER, "with {0.51}–{0.74} over its last four epochs there.",
          OR6_1.span(4.56e6, 4.8e6, "min"), OR6_1.span(4.56e6, 4.8e6, "max")),
    claim(PAPER, "to 0.34 rad (19°) at 4.72M, with {0.61}–{0.84}\nover its last eight epochs.",
          OR6_0.span(4.24e6, 4.8e6, "min"), OR6_0.span(4.24e6, 4.8e6, "max")),
    claim(PAPER, "It has stopped rising: {0.22}–{0.49} over the 20 epochs after 3.2M (its best, {0.4875}, at {3.92M} and\n"
                 "4.08M).", BSPH.span(3.28e6, 4.8e6, "min"), BSPH.span(3.28e6, 4.8e6, "max"), BSPH.best(), BSPH.best_steps()),
    claim(PAPER, "full joint control has not ({0.006} at best).", JOINTS.span(0, 8e5, "max")),
    claim(PAPER, "({0.04} against {0.43} at 1.6M, {11} times less)", JOINTS.at(1.6e6), EIG7.at(1.6e6),
          ratio(EIG7.at(1.6e6), JOINTS.at(1.6e6))),
    claim(PAPER, "wavered between {0.33} and {0.51} over\nits last four epochs",
          EIG7.span(1.36e6, 1.6e6, "min"), EIG7.span(1.36e6, 1.6e6, "max")),
    claim(PAPER, "still rising at the budget ({0.06}–{0.21} over its\nlast eight epochs)",
          MESH.span(1.84e6, 2.4e6, "min"), MESH.span(1.84e6, 2.4e6, "max")),
    claim(PAPER, "(experiment 3: {0.43} at 1.6M) the dumbbell learns about {five} times more slowly ({0.08}\nat 1.6M)",
          EIG7.at(1.6e6), ratio(EIG7.at(1.6e6), MESH.at(1.6e6)), MESH.at(1.6e6)),

    # ---- exploration.md
    claim(EXPLORATION, "It ran {24} epochs ({1.92M} env steps, {56} min)",
                   PAIR.at(1.92e6, "epoch"), Run(PAIR.path).at(1.92e6, "env_steps"),
          PAIR.wall_min_at(1.92e6)),
    claim(EXPLORATION, "**success {0.685}, high goals {0.59} ({95}\ngoals), low goals {0.77}, lifted in {57 %} of "
                       "the episodes**",
          json_field(PAIR_EVAL, "success_rate"), json_field(PAIR_EVAL, "success_high"), json_field(PAIR_EVAL, "high_goals"),
          json_field(PAIR_EVAL, "success_low"), json_field(PAIR_EVAL, "lift_rate")),
    claim(EXPLORATION, "**success {0.295}, high goals {0.26}, low goals {0.32}, lifted in {61 %}** (seed 0 at 2.4M: "
                       "{0.685}, {0.59},\n{0.77}, {57 %})",
          json_field(PAIR1_EVAL, "success_rate"), json_field(PAIR1_EVAL, "success_high"),
          json_field(PAIR1_EVAL, "success_low"), json_field(PAIR1_EVAL, "lift_rate"),
          json_field(PAIR_EVAL, "success_rate"), json_field(PAIR_EVAL, "success_high"),
          json_field(PAIR_EVAL, "success_low"), json_field(PAIR_EVAL, "lift_rate")),
    claim(EXPLORATION, "its success is not ({0.36} against\n{0.69} at 1.6M)",
          Run(E + "exploration_reduced/grasped_start_demos_bc_s1").at(1.6e6), PAIR.at(1.6e6)),
    claim(EXPLORATION, "high-goal success {0.38} at 800k and {0.67} at its best ({1.6M})",
          PAIR.at(8e5, "success_high"), PAIR.best("success_high"), PAIR.best_steps("success_high")),
    claim(EXPLORATION, "(best\ntest epoch {0.69} / {0.67} at {1.6M})",
                   PAIR.best(), PAIR.best("success_high"), PAIR.best_steps()),
    claim(EXPLORATION, "and finished its {30} epochs ({2.4M}, {71} min in all)",
          PAIR.final("epoch"), PAIR.final_steps(), PAIR.wall_min()),

    claim(EXPLORATION, "Success {0.71} over these {100} episodes", pair_diag(r"epoch \d+: success (\S+),"),
          pair_diag(r"--episodes (\d+)")),
    claim(EXPLORATION, "| low ({60}) | {45} | {15} | 0 | 0 |", pair_diag(r"low \S+ \((\d+) goals\)"),
          pair_diag(r"low goals by outcome: .*?success (\d+)"), pair_diag(r"low goals by outcome: pushed (\d+)")),
    claim(EXPLORATION, "| high ({40}) | {26} | 0 | {7} | {7} |", pair_diag(r"high \S+ \((\d+) goals\)"),
          pair_diag(r"high goals by outcome: .*?success (\d+)"), pair_diag(r"high goals by outcome: dropped (\d+)"),
          pair_diag(r"high goals by outcome: .*?held_off_goal (\d+)")),
    claim(EXPLORATION, "(mean +{0.80}, +{0.82}, +{0.83}; the lowest",
          *(pair_diag(r"success on high goals \(\d+\): mean per actuator \[" + r"\S+\s+" * i + r"([-\d.]+)") for i in (1, 2, 3))),
    claim(EXPLORATION, "goes is −{0.06})", pair_diag(r"success on high goals \(\d+\): .*?lowest \[\S+\s+([-\d.]+)", -1)),
    claim(EXPLORATION, "(mean +{0.40}, +{0.14}, +{0.37},",
          *(pair_diag(r"failure on high goals \(\d+\): mean per actuator \[" + r"\S+\s+" * i + r"([-\d.]+)") for i in (1, 2, 3))),
    claim(EXPLORATION, "down to −{0.57})", pair_diag(r"failure on high goals \(\d+\): .*?lowest \[\S+\s+\S+\s+([-\d.]+)", -1)),
    claim(EXPLORATION, "every one of the {14} lifted", pair_diag(r"failure on high goals \((\d+)\)")),

    # ---- docs/results/README.md
    claim(RESULTS, "| seed 1 (`parallel_jaw_cube_s1/`, stopped at {2.0M}: {0.76}) |", CUBE_S1.final_steps(), CUBE_S1.final()),
    claim(RESULTS, "Seed 0 stopped itself at the authors' early stop (success ≥ 0.95) after {49} minutes.", CUBE_S0.wall_min()),
    claim(RESULTS, "**met** (0.83); ≥ 0.9 after — **met**\n({0.92} at 1.76M, {0.96} at 1.92M); one run ≤ 2.5 h — **met** "
                   "({49} min).", CUBE_S0.at(1.76e6), CUBE_S0.at(1.92e6), CUBE_S0.wall_min()),
    claim(RESULTS, "is slower: {0.54} at 1.6M, 0.75 at {1.84M},\n{0.76} at 2.0M;",
          CUBE_S1.at(1.6e6), CUBE_S1.first_reach(0.75), CUBE_S1.at(2.0e6)),
    *(claim(RESULTS, f"| {label} | {seed} | {{0.2}} | {{{floor}}} | {{1.000}} / {{{last3}}} | {{{loss}}} | −{{{q}}} |",
            parity(prec, seed, "threshold"), parity(prec, seed, "floor_at_env_steps"),
            parity(prec, seed, "success_last"), parity(prec, seed, "success_last3"), parity(prec, seed, "critic_loss"),
            parity(prec, seed, "mean_q", -1.0))
      for label, prec, seed, floor, last3, loss, q in [
          ("bf16", "bf16", 0, "95k", "0.996", "0.123", "2.32"), ("fp32", "fp32", 0, "75k", "0.996", "0.119", "2.22"),
          ("bf16", "bf16", 1, "80k", "0.992", "0.122", "2.22"), ("fp32", "fp32", 1, "85k", "1.000", "0.123", "2.30"),
          ("bf16 compiled", "bf16c", 0, "75k", "0.996", "0.117", "2.11"),
          ("bf16 compiled", "bf16c", 1, "70k", "1.000", "0.118", "2.07")]),
    *(claim(RESULTS, f"| `{env}` | {{{pct} %}}", jsonl_field("bench_scripted_env.jsonl", {"env_id": env}, "success_rate"))
      for env, pct in [("DextGen/ParallelJawCube-v2", 100), ("DextGen/BarrettSphere-v2", 100),
                       ("DextGen/ShadowSphere-v2", 87), ("DextGen/ParallelJawSphere-v2", 100),
                       ("DextGen/ParallelJawCylinder-v2", 58)]),
    claim(RESULTS, "| goal missed {10}, dropped {3} | 60 % met |",
          jsonl_failures("DextGen/ShadowSphere-v2", "goal_missed"), jsonl_failures("DextGen/ShadowSphere-v2", "dropped")),
    claim(RESULTS, "| not lifted {35}, goal missed {6}, dropped {1} | — |",
          jsonl_failures("DextGen/ParallelJawCylinder-v2", "not_lifted"),
          jsonl_failures("DextGen/ParallelJawCylinder-v2", "goal_missed"),
          jsonl_failures("DextGen/ParallelJawCylinder-v2", "dropped")),

    # ---- paper.md: experiment 2 with grasps that lift
    *(claim(PAPER, f"| {label} | {{{a}}} | {{{b}}} | {{{c}}} | {{{d}}} |",
            json_field(PG + f, "success_rate"), json_field(PG + f, "success_high"), json_field(PG + f, "success_low"),
            json_field(PG + f, "lift_rate"))
      for label, f, a, b, c, d in [
          ("the sphere policy on the cylinder (no cylinder training)", "sphere_s0/eval_cylinder_200.json", "0.530",
           "0.305", "0.733", "0.505"),
          ("pre-trained, 800k on the cylinder", "pretrained_s0/eval_200.json", "0.565", "0.474", "0.648", "0.575"),
          ("from scratch, 800k on the cylinder", "scratch_s0/eval_200.json", "0.620", "0.547", "0.686", "0.600")]),
    claim(PAPER, "wall\ntime {31}, {23} and {21} minutes.", Run(PG + "sphere_s0").wall_min(),
          Run(PG + "pretrained_s0").wall_min(), Run(PG + "scratch_s0").wall_min()),

    claim(PAPER, "**It did not learn within 800k:** test success {0.013} after the first epoch, {0.025} at its best\n({720k}), "
                 "{0.000} at 800k, the lift rate never above {0.025}",
          Run(E + "eigengrasps_grasp_reduced/eigengrasps_7_s0").at(8e4),
          Run(E + "eigengrasps_grasp_reduced/eigengrasps_7_s0").best(),
          Run(E + "eigengrasps_grasp_reduced/eigengrasps_7_s0").best_steps(),
          Run(E + "eigengrasps_grasp_reduced/eigengrasps_7_s0").final(),
          Run(E + "eigengrasps_grasp_reduced/eigengrasps_7_s0").best("lift_rate")),
    claim(PAPER, "low goals ({0.53} of them)", json_field(E + "eigengrasps_grasp_reduced/eigengrasps_7_s0/eval_grasped_start_50.json",
                                                    "success_low")),
    claim(PAPER, "seed 0, 800k env steps; host AMD EPYC Zen 5, session of 2026-12-23, {25} minutes",
          Run(E + "eigengrasps_grasp_reduced/eigengrasps_7_s0").wall_min()),

    # ---- time_to_grasp/README.md
    *(claim(TIME, f"| {label} | {{{eps}}} | {{{share} %}} | {{{rel}}}× |",
            bench_json(f"time_to_grasp/bench_b{b}.json", "env_steps_per_s"), bench_share(b),
            ratio(bench_json(f"time_to_grasp/bench_b{b}.json", "env_steps_per_s"),
                  bench_json("time_to_grasp/bench_b2048.json", "env_steps_per_s")))
      for label, b, eps, share, rel in [
          ("2048 (the paper's global 4096, `configs/parallel_jaw_cube.yaml`)", 2048, 316, 87, "1.00"),
          ("1024", 1024, 549, 81, "1.74"), ("512", 512, 927, 71, "2.94"), ("256", 256, 1376, 58, "4.36")]),
    *(claim(TIME, f"| {label} | {{{bf}}} | {{{fp}}} | {{{rel}}}× |",
            bench_json(f"time_to_grasp/bench_zen5_b{b}_bf16.json", "env_steps_per_s"),
            bench_json(f"time_to_grasp/bench_zen5_b{b}_fp32.json", "env_steps_per_s"),
            ratio(bench_json(f"time_to_grasp/bench_zen5_b{b}_bf16.json", "env_steps_per_s"),
                  bench_json(f"time_to_grasp/bench_zen5_b{b}_fp32.json", "env_steps_per_s")))
      for label, b, bf, fp, rel in [("2048 (the paper's)", 2048, 771, 261, "2.95"),
                                    ("512 (`configs/small_machine.yaml`)", 512, 1612, 791, "2.04")]),
    claim(TIME, "So with bf16 batch 512 is still {2.1}× the paper config's speed a step",
          ratio(bench_json("time_to_grasp/bench_zen5_b512_bf16.json", "env_steps_per_s"),
                bench_json("time_to_grasp/bench_zen5_b2048_bf16.json", "env_steps_per_s"))),
    claim(TIME, "seed 0's env steps give {23.9} there; the paper's\n  config {34.2}, estimated",
          ttg("batch 512", 0, "zen5_min_to_0.75"), ttg("batch 2048 (paper)", 0, "zen5_min_to_0.75")),
    claim(TIME, "- **Batch 256 is {4.36}× faster a step",
            ratio(bench_json("time_to_grasp/bench_b256.json", "env_steps_per_s"),
                                                            bench_json("time_to_grasp/bench_b2048.json", "env_steps_per_s"))),
    claim(TIME, "It needs {1.5}× the paper's env steps ({2.36M} against\n  {1.60M} and {1.84M}) for {2.9}× its speed.",
          ratio(B512.first_reach(0.75), CUBE_S0.first_reach(0.75)), B512.first_reach(0.75), CUBE_S0.first_reach(0.75),
          CUBE_S1.first_reach(0.75), ratio(bench_json("time_to_grasp/bench_b512.json", "env_steps_per_s"),
                                           bench_json("time_to_grasp/bench_b2048.json", "env_steps_per_s"))),
    claim(TIME, "success on\n  table goals first ({0.75} of the low goals at 1.6M, high goals {0.03}), then the lift "
                "(high goals\n  {0.32} at 1.96M, {0.62} at 2.36M).",
          B512.at(1.6e6, "success_low"), B512.at(1.6e6, "success_high"), B512.at(1.9632e6, "success_high"),
          B512.at(2.3632e6, "success_high")),
    claim(TIME, "at 1.92M it was at {0.39} and\n  still a pusher (high goals {0.03}), where batch 512 had {0.54} (at "
                "1.88M) and the paper's config {0.96}.",
          B256.final(), B256.final("success_high"), B512.at(1.8832e6), CUBE_S0.final()),
    claim(TIME, "(batch 512: {49} min to 2.36M)", B512.wall_min_at(2.3632e6)),
    claim(TIME, "| batch 2048, the paper's (`parallel_jaw_cube_s0/`, an earlier session) | {1.60M} | {1.76M} | "
                "{82.8} | {91.0} | {34.2} | {37.6} | {42.7} (its own clock) | {0.96} at {1.92M} (early stop)",
          CUBE_S0.first_reach(0.75), CUBE_S0.first_reach(0.9), ttg("batch 2048 (paper)", 0, "amd_min_to_0.75"),
          ttg("batch 2048 (paper)", 0, "amd_min_to_0.9"), ttg("batch 2048 (paper)", 0, "zen5_min_to_0.75"),
          ttg("batch 2048 (paper)", 0, "zen5_min_to_0.9"), ttg("batch 2048 (paper)", 0, "intel_min_to_0.75"),
          CUBE_S0.final(), CUBE_S0.final_steps()),
    claim(TIME, "| the same, seed 1 (`parallel_jaw_cube_s1/`) | {1.84M} | — ({0.76} at {2.0M}) | {95.2} | — | {39.3} | — | {46.5} "
                "| {0.76} at {2.0M} |",
          CUBE_S1.first_reach(0.75), CUBE_S1.final(), CUBE_S1.final_steps(), ttg("batch 2048 (paper)",
                                                                             1, "amd_min_to_0.75"),
          ttg("batch 2048 (paper)", 1, "zen5_min_to_0.75"),
          ttg("batch 2048 (paper)", 1, "intel_min_to_0.75"), CUBE_S1.final(), CUBE_S1.final_steps()),
    claim(TIME, "| **{2.36M}** | — (stopped at {2.37M}) | **{42.2}** | — | **{23.9}** | — | not measured | {0.81} at {2.36M} | {0.62} "
                "| {0.62} |",
          B512.first_reach(0.75), B512.final_steps(), ttg("batch 512", 0, "amd_min_to_0.75"),
          ttg("batch 512", 0, "zen5_min_to_0.75"),
          B512.best(), B512.best_steps(), B512.at(2.3632e6, "success_high"), B512.at(2.3632e6, "lift_rate")),
    claim(TIME, "| **{2.16M}** | **{2.64M}** | {38.5} | {47.1} | **{21.8} (its own clock: {20.6})** | **{26.7} (own clock: "
                "{26.0})** | not measured | {0.97} at {2.96M} (early stop at ≥ 0.95) | {0.96} | {0.75} |",
          B512_S1.first_reach(0.75), B512_S1.first_reach(0.9), ttg("batch 512", 1, "amd_min_to_0.75"),
          ttg("batch 512", 1, "amd_min_to_0.9"), ttg("batch 512", 1, "zen5_min_to_0.75"),
          ttg("batch 512", 1, "zen5_own_min_to_0.75"), ttg("batch 512", 1, "zen5_min_to_0.9"),
          ttg("batch 512", 1, "zen5_own_min_to_0.9"), B512_S1.final(), B512_S1.final_steps(),
          B512_S1.final("success_high"), B512_S1.final("lift_rate")),
    claim(TIME, "Its own clock: {0.79} at {2.16M} env steps after **{20.6} minutes**, {0.91} at {2.64M} after **{26.0}**, "
                "{0.97}\nat {2.96M} after {29.5} (early stop); {0.82} at 2.4M.",
          B512_S1.value_first_reach(0.75), B512_S1.first_reach(0.75), ttg("batch 512", 1, "zen5_own_min_to_0.75"),
          B512_S1.at(2.64e6), B512_S1.first_reach(0.9), ttg("batch 512", 1, "zen5_own_min_to_0.9"),
          B512_S1.final(), B512_S1.final_steps(), B512_S1.wall_min_at(2.96e6), B512_S1.at(2.4e6)),
    claim(TIME, "**met** by batch 512 on both seeds ({42.2} and {38.5} min:",
          ttg("batch 512", 0, "amd_min_to_0.75"), ttg("batch 512", 1, "amd_min_to_0.75")),
    claim(TIME, "and, estimated, by the grasped-start winner\n  ({21.6} and {18.5} min).",
          ttg("batch 512 + grasped starts", 0, "amd_min_to_0.75"), ttg("batch 512 + grasped starts", 1, "amd_min_to_0.75")),
    claim(TIME, "**met** by batch 512 seed 1 ({47.1} min) and, estimated,\n  by the winner ({23.2} and {21.6} min).",
          ttg("batch 512", 1, "amd_min_to_0.9"), ttg("batch 512 + grasped starts", 0, "amd_min_to_0.9"), ttg("batch 512 + grasped starts", 1, "amd_min_to_0.9")),
    claim(TIME, "(0.75 after {9.8} and {7.2} min; 0.9 after {10.4} and {8.5}). Batch 512 alone missed it by a\n"
                "  minute ({20.6},",
          ttg("batch 512 + grasped starts", 0, "zen5_own_min_to_0.75"), ttg("batch 512 + grasped starts", 1, "zen5_own_min_to_0.75"), ttg("batch 512 + grasped starts", 0, "zen5_own_min_to_0.9"),
          ttg("batch 512 + grasped starts", 1, "zen5_own_min_to_0.9"), ttg("batch 512", 1, "zen5_own_min_to_0.75")),
    claim(TIME, "**met** ({0.96} at {1.44M} and {1.36M},\n  early stops; 200 episodes {0.915} and {0.955})",
          GS_S0.final(), GS_S0.final_steps(), GS_S1.final_steps(),
          json_field(GS_DIR + "cube_gs_b512_s0/eval_200.json", "success_rate"),
          json_field(GS_DIR + "cube_gs_b512_s1/eval_200.json", "success_rate")),
    grasped_row(0, "| 0 | {1.12M} | {1.20M} | **{9.8}** | **{10.4}** | {21.6} | {23.2} | {0.96} at {1.44M} ({12.2} min) | "
                   "{0.915} | {0.93} | {73 %} |"),
    grasped_row(1, "| 1 | {0.96M} | {1.12M} | **{7.2}** | **{8.5}** | {18.5} | {21.6} | {0.96} at {1.36M} ({10.3} min) | "
                   "{0.955} | {0.98} | {68.5 %} |"),
    claim(TIME, "| batch 256 (`cube_b256_s0/`, the same session, stopped at {1.92M}) | — | — | — | — | not measured | — | not measured | "
                "{0.39} at {1.92M} | {0.03} | {0.39} |",
          B256.final_steps(), B256.final(), B256.final_steps(), B256.final("success_high"), B256.final("lift_rate")),
]


# ---------------------------------------------------------------- table markers ------

MARKER = re.compile(r"<!--\s*recompute:(.*?)-->", re.S)
SPEC = re.compile(r'^\s*"([^"]+)"\s*=\s*(.+?)(?::(\w+))?\s*$')
CELL = re.compile(r"^\s*(π|\d+(?:\.\d+)?)(?:\s*\((\d+(?:\.\d+)?[Mk])\))?(?:\s+at\s+(π|\d+(?:\.\d+)?))?")


@dataclass
class Check:
    doc: str
    where: str  # the quote, or "table at line N, row R, column C"
    doc_text: str
    what: str
    value: float | None
    ok: bool
    error: str = ""

    def line(self) -> str:
        got = "?" if self.value is None else f"{self.value:.6g}"
        mark = "ok      " if self.ok else "MISMATCH"
        tail = f" ({self.error})" if self.error else ""
        return f"{mark} {self.doc}: {self.where}: doc {self.doc_text!r}, file {got} [{self.what}]{tail}"


def _clean(cell: str) -> str:
    return cell.replace("**", "").replace("`", "").strip()


def _cells(line: str) -> list[str]:
    return [c for c in line.strip().strip("|").split("|")]


def _steps(label: str) -> DocNumber | None:
    m = re.match(r"^\s*(\d+(?:\.\d+)?[Mk]?)", _clean(label))
    return parse_number(m.group(1)) if m else None


def _check(doc: str, where: str, text: str, q: Quantity, root: Path) -> Check:
    try:
        number = parse_number(text)
        value = q.get(root)
    except Exception as e:  # noqa: BLE001 - a missing file or epoch is a mismatch, named
        return Check(doc, where, text, q.what, None, False, f"{type(e).__name__}: {e}")
    return Check(doc, where, text, q.what, value, matches(number, value))


def check_tables(doc: str, text: str, root: Path) -> list[Check]:
    checks: list[Check] = []
    lines = text.splitlines()
    marked: set[int] = set()  # the first line of each table that has a marker
    for m in MARKER.finditer(text):
        body = m.group(1)
        start = text[: m.end()].count("\n") + 1
        header_steps = "steps in the header row" in body
        specs: list[tuple[str, str, str]] = []
        skips: list[str] = []
        for raw in body.splitlines()[1:]:
            if raw.strip().startswith("skip ="):
                skips.append(raw.split("=", 1)[1].strip())
                continue
            s = SPEC.match(raw)
            if s:
                specs.append((s.group(1), s.group(2), s.group(3) or "success_rate"))
            elif raw.strip():
                checks.append(Check(doc, f"marker at line {start}", raw.strip(), "a marker line", None, False,
                                    'expected "label" = run[:column] or skip = text'))
        i = start
        while i < len(lines) and not lines[i].strip():
            i += 1
        marked.add(i)
        table = []
        while i < len(lines) and lines[i].lstrip().startswith("|"):
            table.append(_cells(lines[i]))
            i += 1
        where0 = f"table below the marker at line {start}"
        if len(table) < 3:
            checks.append(Check(doc, where0, "", "a markdown table", None, False, "no table below the marker"))
            continue
        header, rows = [_clean(c) for c in table[0]], table[2:]
        for label, run, col in specs:
            if header_steps:
                hits = ([r for r in rows if _clean(r[0]) == label]
                        or [r for r in rows if _clean(r[0]).startswith(label)])
                if len(hits) != 1:
                    checks.append(Check(doc, where0, label, "a row label", None, False, f"{len(hits)} rows match"))
                    continue
                pairs = [(header[j], hits[0][j]) for j in range(1, len(header))]
            else:
                idx = ([j for j, h in enumerate(header) if h == label]
                       or [j for j, h in enumerate(header) if h.startswith(label)])
                if len(idx) != 1:
                    checks.append(Check(doc, where0, label, "a column header", None, False, f"{len(idx)} columns match"))
                    continue
                pairs = [(r[0], r[idx[0]]) for r in rows if not any(_clean(r[0]).startswith(s) for s in skips)]
            for step_label, cell in pairs:
                c = CELL.match(_clean(cell))
                steps = _steps(step_label)
                if not c or steps is None:
                    continue
                value_text, moved, tol_text = c.groups()
                if moved:
                    steps = parse_number(moved)
                where = f"{where0}, {label!r} at {_clean(step_label)}"
                runs = [r.strip() for r in run.split(" / ")]
                if len(runs) > 1:  # "0.09 / 0.13": one number a run
                    values = re.findall(r"π|\d+(?:\.\d+)?", _clean(cell))
                    for r_, v_ in zip(runs, values):
                        try:
                            row = row_at(_metrics(root, r_), steps.value, steps.tolerance)
                            checks.append(Check(doc, where, v_, f"{r_}/metrics.csv: {col} at {row['env_steps']:.0f}",
                                                row[col], matches(parse_number(v_), row[col])))
                        except Exception as e:  # noqa: BLE001
                            checks.append(Check(doc, where, v_, f"{r_}/metrics.csv: {col}", None, False,
                                                f"{type(e).__name__}: {e}"))
                    continue
                rows_ = None
                try:
                    rows_ = _metrics(root, run)
                    row = row_at(rows_, steps.value, steps.tolerance)
                except Exception as e:  # noqa: BLE001
                    checks.append(Check(doc, where, value_text, f"{run}/metrics.csv: {col}", None, False,
                                        f"{type(e).__name__}: {e}"))
                    continue
                number = parse_number(value_text)
                value = row[col]
                checks.append(Check(doc, where, value_text, f"{run}/metrics.csv: {col} at {row['env_steps']:.0f}",
                                    value, matches(number, value)))
                if tol_text:
                    tol = row["threshold"]
                    checks.append(Check(doc, where + " (tolerance)", tol_text,
                                        f"{run}/metrics.csv: threshold at {row['env_steps']:.0f}", tol,
                                        matches(parse_number(tol_text), tol)))
    # every table against env steps is tied to its runs: one without a marker is a mismatch
    for i, line in enumerate(lines):
        head = line.lstrip()
        if (head.startswith("|") and i not in marked and i + 1 < len(lines)
                and lines[i + 1].lstrip().startswith("| ---")
                and _clean(_cells(head)[0]).startswith("env steps")
                and (i == 0 or not lines[i - 1].lstrip().startswith("|"))):
            checks.append(Check(doc, f"table at line {i + 1}", _clean(_cells(head)[0]), "a recompute marker",
                                None, False, "a table against env steps without a <!-- recompute: --> marker"))
    return checks


def check_claims(claims: list[Claim], root: Path) -> list[Check]:
    checks = []
    texts: dict[str, str] = {}
    for c in claims:
        if c.doc not in texts:
            texts[c.doc] = (root / c.doc).read_text()
        plain = c.quote.replace("{", "").replace("}", "")
        where = c.quote if len(c.quote) < 90 else c.quote[:87] + "..."
        where = where.replace("\n", " ")
        numbers = re.findall(r"\{([^}]*)\}", c.quote)
        if len(numbers) != len(c.quantities):
            checks.append(Check(c.doc, where, "", "the claim's line", None, False,
                                f"{len(numbers)} numbers in braces, {len(c.quantities)} quantities"))
            continue
        if plain not in texts[c.doc]:
            checks.append(Check(c.doc, where, "", "the quote", None, False, "the quoted text is not in the doc"))
            continue
        for text, q in zip(numbers, c.quantities):
            checks.append(_check(c.doc, where, text, q, root))
    return checks


def check_summaries(root: Path) -> list[Check]:
    """Each experiment's summary.csv (the runner's milestones, which the write-ups point to)
    against its runs' metrics.csv: first, best and last success, the env steps, the env steps to
    0.75 and 0.95, and the high-goal and lift columns where it has them."""
    checks = []
    derived = {  # summary column: (metrics column, how)
        "env_steps": ("env_steps", "last"), "epochs": ("epoch", "last"),
        "first_success": ("success_rate", "first"), "best_success": ("success_rate", "max"),
        "final_success": ("success_rate", "last"), "best_success_high": ("success_high", "max"),
        "final_success_high": ("success_high", "last"), "final_lift_rate": ("lift_rate", "last"),
    }
    for path in sorted((root / "docs/results/experiments").glob("*/summary.csv")):
        rel = str(path.relative_to(root))
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
        for row in rows:
            run = str(path.parent.relative_to(root / "docs/results") / f"{row['arm']}_s{row['seed']}")
            try:
                metrics = _metrics(root, run)
            except OSError as e:
                checks.append(Check(rel, f"{row['arm']} seed {row['seed']}", "", "its run", None, False, str(e)))
                continue
            for col, text in row.items():
                if col in ("arm", "seed"):
                    continue
                if col.startswith("steps_to_"):
                    level = float(col.removeprefix("steps_to_"))
                    value = next((r["env_steps"] for r in metrics if r["success_rate"] >= level), None)
                    what = f"{run}/metrics.csv: env steps of the first epoch with success_rate >= {level}"
                elif col in derived:
                    mcol, how = derived[col]
                    vals = [r[mcol] for r in metrics]
                    value = {"first": vals[0], "last": vals[-1], "max": max(vals)}[how]
                    what = f"{run}/metrics.csv: {how} {mcol}"
                else:
                    continue
                where = f"{row['arm']} seed {row['seed']}, {col}"
                if text == "":  # not reached, or a column the env has no measure for (nan: a Reach task lifts nothing)
                    checks.append(Check(rel, where, "(empty)", what, value,
                                        value is None or (isinstance(value, float) and math.isnan(value))))
                else:
                    ok = value is not None and abs(float(text) - value) <= 1e-9 * max(1.0, abs(value))
                    checks.append(Check(rel, where, text, what, value, ok))
    return checks


TABLE_DOCS = [PAPER, README, EXPLORATION, TIME, RESULTS]


def run_checks(root: Path = REPO, claims: list[Claim] | None = None) -> list[Check]:
    _CACHE.clear()
    checks = check_claims(CLAIMS if claims is None else claims, root)
    for doc in TABLE_DOCS:
        checks += check_tables(doc, (root / doc).read_text(), root)
    return checks + check_summaries(root)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--root", type=Path, default=REPO, help="the repository to check (default: this one)")
    args = ap.parse_args(argv)
    checks = run_checks(args.root.resolve())
    bad = [c for c in checks if not c.ok]
    if args.json:
        print(json.dumps({
            "checked": len(checks), "mismatches": len(bad),
            "checks": [c.__dict__ for c in checks],
        }, indent=1, default=str))
    else:
        for c in checks:
            print(c.line())
        print(f"{len(checks)} numbers checked, {len(bad)} mismatches")
        for c in bad:
            print("  " + c.line(), file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
