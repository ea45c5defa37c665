"""Markdown tables of the benchmark JSON lines (docs/results/bench_*.jsonl), for README.md.

Usage: python docs/results/tables.py > /tmp/tables.md
"""

import json
from pathlib import Path

HERE = Path(__file__).parent
BARS = {("parallel_jaw", "cube"): 0.95, ("barrett", "sphere"): 0.85, ("barrett", "cylinder"): 0.85,
        ("shadow", "sphere"): 0.60}


def rows(section: str) -> list[dict]:
    path = HERE / f"bench_{section}.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def span(rs: list[dict], key: str, digits: int = 2) -> str:
    """``min–max`` of ``key`` over the rows that have it."""
    v = [r[key] for r in rs if key in r]
    return f"{min(v):.{digits}f}–{max(v):.{digits}f}" if v else "–"


def main() -> None:
    print("### Physics (`dextgen bench physics --hand H [--object O] --json`, raw mj_step per second)\n")
    print("| hand | no object | cube | sphere | cylinder | mesh |\n| --- | --- | --- | --- | --- | --- |")
    table: dict[str, dict] = {}
    for r in rows("physics"):
        table.setdefault(r["hand"], {})[r["object"]] = r["steps_per_s"]
    for hand, d in table.items():
        cells = " | ".join(f"{d[o] / 1000:.1f}k" for o in (None, "cube", "sphere", "cylinder", "mesh"))
        print(f"| {hand} | {cells} |")

    print("\n### Palm-pose controller (`dextgen bench ik --hand H --json`, 200 reachable targets, with physics)\n")
    print("| hand | step µs median | p99 | pos err p95 (mm) | rot err p95 (rad) | steps to converge (median) "
          "| converged in 25 steps |\n| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows("ik"):
        print(f"| {r['hand']} | {r['step_us_median']:.0f} | {r['step_us_p99']:.0f} | {r['pos_err_mm_p95']:.2f} "
              f"| {r['rot_err_rad_p95']:.4f} | {r['steps_to_converge_median']:.0f} "
              f"| {r['converged_fraction'] * 100:.0f} % |")

    print("\n### Environments (`dextgen bench env --env ID --steps 5000 --json`)\n")
    print("Means leave out the steps the VM stalled in (`stalled_steps`); raw: the means over all steps.\n")
    print("| id | steps/s | env step µs (mean / median) | physics µs (mean / median) | controller µs (mean) "
          "| overhead ratio (mean / median / raw) | ratio to the env's own physics | repeat run: ratio (mean / median / raw) |\n"
          "| --- | --- | --- | --- | --- | --- | --- | --- |")
    env, env_repeat = rows("env"), rows("env_repeat")
    repeat = {r["env_id"]: r for r in env_repeat}

    def ratios(r: dict) -> str:
        raw = r.get("overhead_ratio_raw")
        return (f"{r['overhead_ratio']:.2f} / {r['overhead_ratio_median']:.2f}"
                + ("" if raw is None else f" / {raw:.2f}"))

    for r in env:
        own = r.get("overhead_ratio_in_env_physics")
        rep = repeat.get(r["env_id"])
        print(f"| {r['env_id']} | {r['steps_per_s']:.0f} | {r['env_step_us']:.0f} / {r['env_step_median_us']:.0f} "
              f"| {r['physics_us']:.0f} / {r['physics_median_us']:.0f} | {r['controller_us']:.0f} "
              f"| {ratios(r)} | {'' if own is None else f'{own:.2f}'} | {'' if rep is None else ratios(rep)} |")
    for name, rs in (("env", env), ("env_repeat", env_repeat)):
        if rs:
            print(f"\n`bench_{name}.jsonl`: ratio {span(rs, 'overhead_ratio')} "
                  f"({sum(r['overhead_ratio'] > 1.25 for r in rs)} of {len(rs)} over 1.25), "
                  f"median {span(rs, 'overhead_ratio_median')}, raw {span(rs, 'overhead_ratio_raw')}, "
                  f"to the env's own physics {span(rs, 'overhead_ratio_in_env_physics')}, "
                  f"stalled steps {span(rs, 'stalled_steps', 0)}.")

    for r in rows("update"):
        print("\n### DDPG update (`dextgen bench update --json`, 1 thread, batch 256, 4×256 nets)\n")
        print(f"update {r['update_ms']} ms; matmul floor {r['matmul_floor_ms']} ms (timed interleaved with the "
              f"update) → ratio {r['ratio']}; floor timed back to back with hot caches "
              f"{r['matmul_floor_hot_ms']} ms → ratio_hot {r['ratio_hot']}.")

    for r in rows("allreduce"):
        print("\n### Gradient all_reduce (`dextgen bench allreduce --json`, 2 gloo workers)\n")
        print(f"{r['megabytes']} MB ({r['numel']} float32: the DDPG gradients) in {r['allreduce_ms']} ms "
              f"({r['gbytes_per_s']} GB/s; latency {r['latency_ms']} ms); launched before a "
              f"{r['backward_ms']} ms backward pass, {r['overlap_hidden_ms']} ms of it is hidden.")

    print("\n### Scripted pick-and-place (`dextgen scripted --hand H --object O --episodes 100 --seed 0 --json`)\n")
    print("| hand / object | success | failures | bar |\n| --- | --- | --- | --- |")
    for r in rows("scripted"):
        bar = BARS[(r["hand"], r["object"])]
        verdict = "met" if r["success_rate"] >= bar else "MISSED"
        print(f"| {r['hand']} / {r['object']} | {r['success_rate'] * 100:.0f} % | {r['failures'] or '—'} "
              f"| {bar * 100:.0f} % {verdict} |")

    for r in rows("retarget"):
        print("\n### Retargeting (`dextgen-retarget bench --json`, ShadowHand, 200 synthetic grasps, one core)\n")
        print(f"{r['ms_per_grasp']:.2f} ms per grasp (goal ≤ 2 ms); keypoint error median "
              f"{r['keypoint_err_mm_median']:.2f} mm (p95 {r['keypoint_err_mm_p95']:.1f}); fingertip error median "
              f"{r['fingertip_err_mm_median']:.2f} mm (goal ≤ 10 mm).")

    print("\n### Scaling (`bash docs/results/run_benchmarks.sh scaling`: 3 training epochs of 10 cycles of "
          "`DextGen/ParallelJawReach-v0` on 1 and on 2 workers)\n")
    print("| gradient averaging | threads per worker | 1 worker (env steps/s) | 2 workers (env steps/s) | speedup |\n"
          "| --- | --- | --- | --- | --- |")
    for r in rows("scaling"):
        threads = "torch's default" if r["threads_per_worker"] == 0 else str(r["threads_per_worker"])
        reduce = {"collective": "gloo all_reduce (`--grad-reduce collective`)",
                  "shm": "shared memory (`--grad-reduce shm`; the default `auto` on one machine)"}[r.get("grad_reduce", "collective")]
        print(f"| {reduce} | {threads} | {r['steps_per_s_1_worker']} | {r['steps_per_s_2_workers']} | {r['speedup']} |")


if __name__ == "__main__":
    main()
