#!/usr/bin/env bash
# Retrains a task's shipped model (models/<task>.safetensors) and measures it, in one command:
#   1. a hard-preset training dataset (PROBLEMS instances x 2 solutions) and 30 fresh benchmark
#      instances (the test split of a dataset made with --seed 2: scenes no seed-0 dataset has);
#   2. `dgcs train` (the docs/nn.md default architecture, beta 10, bound rows, STEPS steps), and the
#      untrained control (the same architecture after 1 step);
#   3. bench_trials on the 30 fresh instances (10 trials, REPEATS repeats) for the trained model, the
#      model with half its seeds Rand's (--rand-share 0.5), the control, Rand Data (pool: the
#      training set) and Rand;
#   4. models/<task>.safetensors (`dgcs model strip`: no optimizer state) and its card models/<task>.md
#      with the settings, the training log's last lines and the measured table. Both are written to
#      temp files and renamed, so a failed run leaves the shipped model as it was.
# Usage: scripts/retrain-model.sh TASK [WORK_DIR]   (WORK_DIR default: out/retrain-TASK; reused: the
#   datasets and the checkpoint resume where they stopped, trial results newer than the checkpoints are kept)
#   A trained model whose per-seed success is below its untrained control's is not written (exit 3).
# Environment: PROBLEMS (300), STEPS (400), THREADS and WORKERS (online CPUs), REPEATS (3), FORCE (1: ship anyway),
#   DEVICE (cpu: the same bits on every machine; cuda trains on the GPU, and the card names the GPU),
#   TRIALS_DEVICE (cpu: the backend of the trials' generator), BUILD (build),
#   DATA_PROJECTOR (ipopt: the training dataset's --projector; batched makes it ~the scenes' sampling
#   time, at half Ipopt's success per attempt: docs/dataset-format.md).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
task=${1:?usage: retrain-model.sh TASK [WORK_DIR]}
case $task in pick-place|handover|assembly) ;; *) echo "retrain-model.sh: unknown task '$task'" >&2; exit 2 ;; esac
work=${2:-$here/out/retrain-$task}
build=${BUILD:-$here/build}
dgcs=$build/apps/dgcs
trials=$build/bench/bench_trials
for p in "$dgcs" "$trials"; do [ -x "$p" ] || { echo "retrain-model.sh: $p not built (scripts/build.sh)" >&2; exit 1; }; done
problems=${PROBLEMS:-300}
steps=${STEPS:-400}
threads=${THREADS:-$(nproc)}
workers=${WORKERS:-$(nproc)}
repeats=${REPEATS:-3}
device=${DEVICE:-cpu}
data_projector=${DATA_PROJECTOR:-ipopt}
mkdir -p "$work"
cd "$work"
t0=$(date +%s)

echo "== datasets ($task, $problems instances x 2 solutions; 30 fresh instances)"
"$dgcs" dataset generate --task "$task" --problems "$problems" --solutions 2 --test-problems 4 --test-solutions 2 \
  --projector "$data_projector" --workers "$workers" --progress log --progress-every 60 --out data 2>&1 | tail -1
"$dgcs" dataset generate --task "$task" --problems 1 --solutions 1 --test-problems 30 --test-solutions 1 --seed 2 \
  --workers "$workers" --progress log --out test30 2>&1 | tail -1
t1=$(date +%s)

echo "== training ($steps steps on $device)"
at_step() { [ -f "$1" ] && "$dgcs" model info "$1" | sed -n 1p | grep -q "step $2,"; }  # a finished checkpoint is kept
at_step untrained.safetensors 1 ||
  "$dgcs" train --data data --out untrained.safetensors --steps 1 --beta 10 --eval-every 0 --threads "$threads" \
    --device cpu > untrained.train.log 2>&1
at_step model.safetensors "$steps" ||
  "$dgcs" train --data data --out model.safetensors --steps "$steps" --beta 10 --threads "$threads" --device "$device" \
    --eval-every 100 --eval-scenes 4 --eval-seeds 16 --save-every 50 --log train.csv > train.log 2>&1
tail -1 train.log
t2=$(date +%s)
# the training's wall time, kept for the card when a rerun finds the checkpoint finished
[ $((t2 - t1)) -gt 5 ] || [ ! -f train_seconds ] && echo $((t2 - t1)) > train_seconds

echo "== trials on the 30 fresh instances"
for s in deep deep-mix deep-untrained rand-data rand; do
  case $s in
    deep) extra=(--seeder deep --model model.safetensors) ;;
    deep-mix) extra=(--seeder deep --model model.safetensors --rand-share 0.5) ;;
    deep-untrained) extra=(--seeder deep --model untrained.safetensors) ;;
    *) extra=(--seeder "$s") ;;
  esac
  # a result newer than both checkpoints is kept (a rerun of the script resumes)
  [ "trials_$s.json" -nt model.safetensors ] && [ "trials_$s.json" -nt untrained.safetensors ] && continue
  "$trials" --data test30 --pool data "${extra[@]}" --device "${TRIALS_DEVICE:-cpu}" --trials 10 --repeats "$repeats" --workers "$workers" \
    --first-feasible 16 --json "trials_$s.json.tmp" > "trials_$s.log" 2>&1
  mv "trials_$s.json.tmp" "trials_$s.json"
done
python3 - "$task" > table.md <<'PY'
import json, sys
print("| seeder | mean trials | +- over instances | +- over repeats | solved within 10 | per-seed success | first feasible, median / p95 [ms] (unsolved by 16 seeds) | distinct feasible / s |")
print("|---|---|---|---|---|---|---|---|")
for s, name in [("deep", "shipped model"), ("deep-mix", "shipped model + Rand, share 0.5 (dgcs sample --rand-share 0.5)"), ("deep-untrained", "untrained control"), ("rand-data", "Rand Data"), ("rand", "Rand")]:
    r = json.load(open(f"trials_{s}.json"))
    print(f"| {name} | {r['mean_trials']:.2f} | {r['mean_trials_std_over_instances']:.2f} | "
          f"{r['mean_trials_std_over_repeats']:.2f} | {100 * r['solved_within_trials_mean']:.1f} % | "
          f"{100 * r['per_seed_success_rate']:.1f} % | {r['first_feasible_ms_median']:.0f} / {r['first_feasible_ms_p95']:.0f} "
          f"({r['first_feasible_unsolved']}) | {r['distinct_feasible_per_s']:.2f} |")
PY
cat table.md
t3=$(date +%s)

# A model whose seeds project less often than its untrained control's is not shipped (FORCE=1 ships it
# anyway): models/ is left as it was and the script exits 3.
if [ "${FORCE:-0}" != 1 ]; then
  python3 - <<'PY' || { echo "retrain-model.sh: models/$task.safetensors left as it was (FORCE=1 ships it anyway)" >&2; exit 3; }
import json, sys
t = json.load(open("trials_deep.json"))["per_seed_success_rate"]
u = json.load(open("trials_deep-untrained.json"))["per_seed_success_rate"]
if t < u:
    print(f"retrain-model.sh: the trained model's per-seed success {100 * t:.1f} % is below its untrained control's {100 * u:.1f} %", file=sys.stderr)
    sys.exit(1)
PY
fi

mkdir -p "$here/models"
tmp_model="$here/models/.$task.safetensors.tmp"
tmp_card="$here/models/.$task.md.tmp"
trap 'rm -f "$tmp_model" "$tmp_card"' EXIT
"$dgcs" model strip --in model.safetensors --out "$tmp_model" > /dev/null
{
  echo "# Shipped model: $task"
  echo
  echo "The joint generator G(z, tau) of docs/nn.md for the $task task (generator and critic, no"
  echo "optimizer state). \`dgcs sample --scene S.json\` uses it when no \`--model\` is given; the test"
  echo "\`ShippedModel.*\` checks that it is found and that its seeds project more often than Rand's on"
  echo "fresh scenes. Retrain and measure with \`scripts/retrain-model.sh $task\`."
  echo
  echo "## What it is"
  echo '```'
  "$dgcs" model info "$tmp_model" | sed -n "1s|$tmp_model|models/$task.safetensors|p"
  echo '```'
  echo "Architecture: the docs/nn.md default (encoder 16,32,64,64, features 64, hidden 256,256,256, z 16)."
  echo "Trained $steps steps."
  echo
  echo "## Data and training"
  echo "- \`dgcs dataset generate --task $task --problems $problems --solutions 2 --test-problems 4 --test-solutions 2 --projector $data_projector\`"
  echo "  (hard preset, seed 0): $("$dgcs" dataset inspect data | sed -n 3p | sed 's/^ *//')"
  echo "- \`dgcs train --steps $steps --beta 10 --bound-weight 1 --batch 64 --critic-steps 5 --seed 0 --device $device\`"
  gpu=""
  [ "$device" = cuda ] && gpu=", GPU $(nvidia-smi --query-gpu=name --format=csv,noheader 2> /dev/null | head -1)"
  echo "  on $(uname -m), $(nproc) CPUs ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'))$gpu, $threads threads: $(cat train_seconds) s wall."
  echo "  The log's held-out lines (4 test scenes x 16 seeds, unprojected):"
  echo '```'
  grep "held out" train.log
  echo '```'
  echo
  echo "## Measured: trials to solve 30 fresh instances (bench_trials, Fig. 6 of the paper)"
  echo "The test split of \`dgcs dataset generate --task $task --problems 1 --test-problems 30 --seed 2\`: 10"
  echo "trials per instance (unsolved counts as 10), $repeats repeats, Ipopt max_iter 150 without a wall-clock"
  echo "budget; Rand Data's pool is the training set. First feasible: per instance, 16 fresh seeds projected by"
  echo "$workers worker processes with the pool's early stop, from the seeder's start (for the model: tau's"
  echo "rendering and the generator) to the first feasible result. Measured $(date -u +%Y-%m-%d) by"
  echo "scripts/retrain-model.sh on the machine above."
  echo
  cat table.md
} > "$tmp_card"
mv "$tmp_model" "$here/models/$task.safetensors"
mv "$tmp_card" "$here/models/$task.md"
trap - EXIT
echo "retrain-model.sh: wrote models/$task.safetensors and models/$task.md (datasets $((t1 - t0)) s, training $((t2 - t1)) s, trials $((t3 - t2)) s)"
