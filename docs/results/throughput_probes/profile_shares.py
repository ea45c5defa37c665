"""Shares of one worker's samples in a py-spy raw profile of `dextgen bench train` (session 25).

    py-spy record --subprocesses --nonblocking -r 100 --format raw -o prof.raw -- \
        dextgen bench train --env DextGen/ParallelJawCube-v2 --workers 2 --seconds 45 --json
    python profile_shares.py prof.raw
"""
import collections
import sys

FRAMES = ("compile_wrapper", "SharedMemoryAllReduce._barrier", "FusedAdamStep.step", "BF16Update._refresh",
          "_collect", "_test", "HERReplayBuffer.sample", "DDPGAgent.prepare_update", "_make_envs", "DDPGAgent.__init__")
per_worker: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
for line in open(sys.argv[1]):
    try:
        stack, count = line.rstrip("\n").rsplit(" ", 1)
        count = int(count)
    except ValueError:
        continue
    frames = stack.split(";")
    procs = [i for i, f in enumerate(frames) if f.startswith("process ")]
    if not procs or "-u -m policies.train" not in frames[procs[-1]] or "precision=fp32" in stack:
        continue  # workers of the fast (bf16) run only
    names = {f.split(" (")[0] for f in frames[procs[-1] + 1:]}
    c = per_worker[frames[procs[-1]].split(":")[0]]
    c["total"] += count
    if "DDPGAgent.update" not in names:  # the graph's calls in training, not its build in prepare_update
        names = {n for n in names if not n.endswith("compile_wrapper")}
    for k in FRAMES:
        c[k] += count if any(n == k or n.endswith("." + k) for n in names) else 0
for pid, c in per_worker.items():
    print(pid, {k: round(c[k] / c["total"], 3) for k in FRAMES}, "samples", c["total"])
