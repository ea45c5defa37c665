#!/usr/bin/env bash
# Every benchmark figure of docs/results/README.md, as JSON lines in docs/results/benchmarks.jsonl.
# Run on an otherwise idle machine: `bash docs/results/run_benchmarks.sh` (about 15 minutes on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/../.."
B=.venv/bin/dextgen
OUT=docs/results/benchmarks.jsonl
: > "$OUT"
for h in parallel_jaw barrett shadow; do
  $B bench physics --hand $h --steps 30000 --json >> "$OUT"
  for o in cube sphere cylinder mesh; do $B bench physics --hand $h --object $o --steps 30000 --json >> "$OUT"; done
  $B bench ik --hand $h --json >> "$OUT"
done
for id in ParallelJawReach ParallelJawCube ParallelJawCubeOrient BarrettReach BarrettSphere BarrettCylinder \
          ShadowReach ShadowSphere ShadowCube ShadowMesh; do
  $B bench env --env DextGen/$id-v0 --steps 3000 --json >> "$OUT"
done
$B bench update --json >> "$OUT"
for spec in "parallel_jaw cube" "barrett sphere" "barrett cylinder" "shadow sphere"; do
  set -- $spec
  $B scripted --hand $1 --object $2 --episodes 100 --seed 0 --json >> "$OUT"
done
.venv/bin/dextgen-retarget bench --json >> "$OUT"
# Scaling: env steps per second of the same training epoch on 1 and on 2 workers.
for w in 1 2; do
  rm -rf "/tmp/dextgen_scale_$w"
  $B train --workers $w --env DextGen/ParallelJawReach-v0 --config configs/reach_small.yaml --epochs 1 \
    --cycles 10 --test-episodes 20 --seed 0 --out "/tmp/dextgen_scale_$w" --no-progress --no-tensorboard --json \
    | tail -n 1 > "/tmp/dextgen_scale_$w.json"
done
.venv/bin/python - "$OUT" <<'PY'
import json, sys
r = [json.load(open(f"/tmp/dextgen_scale_{w}.json")) for w in (1, 2)]
rate = [x["env_steps"] / x["wall_s"] for x in r]
line = {"bench": "scaling", "env": r[0]["env_id"], "steps_per_s_1_worker": round(rate[0], 1),
        "steps_per_s_2_workers": round(rate[1], 1), "speedup": round(rate[1] / rate[0], 3)}
open(sys.argv[1], "a").write(json.dumps(line) + "\n")
print(json.dumps(line))
PY
echo "wrote $OUT"
