#!/usr/bin/env bash
# Every benchmark figure of docs/results/README.md, as JSON lines, one file per section:
# docs/results/bench_<section>.jsonl. Run on an otherwise idle machine (about 15 minutes on 2 cores):
#   bash docs/results/run_benchmarks.sh                 # all sections
#   bash docs/results/run_benchmarks.sh env scaling     # some of them
# (env_repeat: the env section once more, into its own file, to show the run-to-run spread)
set -euo pipefail
cd "$(dirname "$0")/../.."
B=.venv/bin/dextgen
D=docs/results
HANDS="parallel_jaw barrett shadow"
sections=${*:-"physics ik env update allreduce scripted scripted_env retarget scaling train"}

scaling() {  # env steps per second of the same training epochs on 1 and on 2 workers
  local threads=$1 reduce=${2:-collective}
  for w in 1 2; do
    rm -rf "/tmp/dextgen_scale_$w"
    $B train --workers $w --threads "$threads" --grad-reduce "$reduce" --env DextGen/ParallelJawReach-v2 \
      --config configs/reach_small.yaml --epochs 3 --cycles 10 --test-episodes 20 --seed 0 \
      --out "/tmp/dextgen_scale_$w" --no-progress --no-tensorboard --json 2>/dev/null | tail -n 1 > "/tmp/dextgen_scale_$w.json"
  done
  .venv/bin/python - "$threads" "$reduce" <<'PY'
import json, sys
r = [json.load(open(f"/tmp/dextgen_scale_{w}.json")) for w in (1, 2)]
rate = [x["env_steps"] / x["wall_s"] for x in r]
print(json.dumps({"bench": "scaling", "env": r[0]["env_id"], "threads_per_worker": int(sys.argv[1]),
                  "grad_reduce": sys.argv[2], "steps_per_s_1_worker": round(rate[0], 1),
                  "steps_per_s_2_workers": round(rate[1], 1), "speedup": round(rate[1] / rate[0], 3)}))
PY
}

for s in $sections; do
  out="$D/bench_$s.jsonl"
  : > "$out"
  case $s in
    physics) for h in $HANDS; do
               $B bench physics --hand $h --steps 30000 --json >> "$out"
               for o in cube sphere cylinder mesh; do $B bench physics --hand $h --object $o --steps 30000 --json >> "$out"; done
             done ;;
    ik) for h in $HANDS; do $B bench ik --hand $h --json >> "$out"; done ;;
    env|env_repeat) for h in ParallelJaw Barrett Shadow; do for o in Reach Cube Sphere Cylinder Mesh; do for v in "" Orient; do
           $B bench env --env DextGen/$h$o$v-v2 --steps 5000 --json >> "$out"
         done; done; done ;;
    update) $B bench update --json >> "$out" ;;
    allreduce) $B bench allreduce --json >> "$out" ;;
    scripted) for spec in "parallel_jaw cube" "barrett sphere" "barrett cylinder" "shadow sphere"; do
                set -- $spec
                $B scripted --hand $1 --object $2 --episodes 100 --seed 0 --json >> "$out"
              done ;;
    scripted_env) for e in ParallelJawCube BarrettSphere ShadowSphere; do
                    $B scripted --env DextGen/$e-v2 --episodes 100 --seed 0 --json >> "$out"
                  done ;;
    train) # a real 2-worker training run, the fast path and fp32 in turn (issue baseline: ddpg_her.yaml)
           $B bench train --env DextGen/ParallelJawCube-v2 --workers 2 --config configs/ddpg_her.yaml --seconds 45 --json >> "$out"
           $B bench train --env DextGen/ParallelJawCube-v2 --workers 2 --config configs/parallel_jaw_cube.yaml \
             --set cycles=10 --set test_episodes=32 --seconds 45 --json >> "$out" ;;
    retarget) .venv/bin/dextgen-retarget bench --json >> "$out" ;;
    scaling) for reduce in collective shm; do scaling 1 $reduce >> "$out"; scaling 0 $reduce >> "$out"; done ;;
    *) echo "unknown section $s" >&2; exit 2 ;;
  esac
  echo "wrote $out"
done
