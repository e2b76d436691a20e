#!/usr/bin/env bash
# Every task trains (issue 10): for each task a small dataset, a short CPU training run with the
# analytic term, and the projected seeds of the trained generator against those of an untrained
# one (step 1) on held-out test scenes; for Pick-and-Place also the two representation changes
# measured one at a time (critic input identity / standard, row scales unit / rows).
# Usage: bench/train_all_tasks.sh OUT_DIR [DGCS_BINARY]
# Sizes (environment): PROBLEMS (300), STEPS (1000), THREADS per run (3), WORKERS (online CPUs),
# EVAL_SCENES (4), EVAL_SEEDS (64), ABLATIONS (1; 0: pick-place with the defaults only),
# TASKS ("pick-place handover assembly": a subset runs only those). Results: OUT_DIR/summary.csv
# (one row per run) and the logs. Resumable: a finished dataset, a training run at STEPS (its
# checkpoint) and a finished projection of a model's seeds (its log) are kept, so an interrupted
# run goes on where it stopped, and two subsets can run at once into one OUT_DIR.
set -euo pipefail
out=${1:?usage: train_all_tasks.sh OUT_DIR [DGCS]}
dgcs=${2:-$(dirname "$0")/../build/apps/dgcs}
problems=${PROBLEMS:-300}
steps=${STEPS:-1000}
threads=${THREADS:-3}
workers=${WORKERS:-$(nproc)}
eval_scenes=${EVAL_SCENES:-4}
eval_seeds=${EVAL_SEEDS:-64}
tasks=${TASKS:-pick-place handover assembly}
has_task() { case " $tasks " in *" $1 "*) return 0 ;; esac; return 1; }
mkdir -p "$out"
arch="--batch 32 --z-dim 8 --encoder-channels 8,16 --feature-dim 32 --hidden 128,128 --critic-steps 3 --seed 1"

start=$(date +%s)
for task in $tasks; do
  [ -f "$out/data-$task/manifest.json" ] && grep -q '"complete": *true' "$out/data-$task/manifest.json" && continue
  "$dgcs" dataset generate --task "$task" --problems "$problems" --solutions 2 --test-problems "$eval_scenes" --test-solutions 2 \
    --out "$out/data-$task" --workers "$workers" --progress log > "$out/data-$task.log" 2>&1
done
echo "datasets: $(( $(date +%s) - start )) s"

# run NAME TASK EXTRA...: trains NAME for $steps steps (and a 1-step copy, the untrained control)
run() {
  local name=$1 task=$2; shift 2
  has_task "$task" || return 0
  if [ -f "$out/$name.safetensors" ] && "$dgcs" model info "$out/$name.safetensors" --json 2> /dev/null |
       python3 -c "import json,sys; sys.exit(0 if json.load(sys.stdin)['iteration'] >= $steps else 1)"; then
    return 0  # trained already
  fi
  "$dgcs" train --data "$out/data-$task" --out "$out/$name.safetensors" --log "$out/$name.csv" --steps "$steps" --beta 10 \
    --eval-every $(( steps / 4 )) --eval-scenes "$eval_scenes" --eval-seeds 16 --save-every "$steps" --threads "$threads" \
    $arch "$@" > "$out/$name.train.log" 2>&1
}
start=$(date +%s)
if [ "${ABLATIONS:-1}" = 1 ]; then
  run pp-identity-unit pick-place --critic-input identity --row-scales unit &
  run pp-standard-unit pick-place --critic-input standard --row-scales unit &
fi
run pp-standard-rows pick-place &
run handover handover &
run assembly assembly &
for task in $tasks; do
  [ -f "$out/untrained-$task.safetensors" ] && continue
  "$dgcs" train --data "$out/data-$task" --out "$out/untrained-$task.safetensors" --steps 1 --beta 10 --eval-every 0 \
    --threads 1 $arch > /dev/null 2>&1 &
done
wait
echo "training: $(( $(date +%s) - start )) s"

# the held-out test scenes as scene files
python3 - "$out" "$eval_scenes" <<'PY'
import json, sys
out, k = sys.argv[1], int(sys.argv[2])
import os
for task in ["pick-place", "handover", "assembly"]:
    if not os.path.exists(f"{out}/data-{task}/test/shard-00000.scenes.json"):
        continue
    scenes = json.load(open(f"{out}/data-{task}/test/shard-00000.scenes.json"))
    for i, s in enumerate(scenes[:k]):
        json.dump(s, open(f"{out}/{task}-test{i}.json", "w"))
PY

summary="$out/summary${SUMMARY_SUFFIX:-}.csv"
echo "run,task,steps,heldout_sq_step0,heldout_sq_end,heldout_median_maxviol_end,projected_feasible,seeds" > "$summary.tmp"
for pair in pp-identity-unit:pick-place pp-standard-unit:pick-place pp-standard-rows:pick-place handover:handover assembly:assembly \
            untrained-pick-place:pick-place untrained-handover:handover untrained-assembly:assembly; do
  name=${pair%%:*}; task=${pair##*:}
  [ -f "$out/$name.safetensors" ] || continue
  feas=0; total=0
  has_task "$task" || continue
  for i in $(seq 0 $(( eval_scenes - 1 ))); do
    grep -q "feasible:" "$out/$name-$i.log" 2> /dev/null ||
    "$dgcs" sample --model "$out/$name.safetensors" --scene "$out/$task-test$i.json" --n "$eval_seeds" --project --workers "$workers" \
      --seed 7 --max-iter 150 --time-budget-ms 0 --out "$out/$name-$i.npz" > "$out/$name-$i.log" 2>&1
    f=$(sed -n 's/.*feasible: *\([0-9]*\) \/ \([0-9]*\).*/\1/p' "$out/$name-$i.log")
    feas=$(( feas + f )); total=$(( total + eval_seeds ))
  done
  first=nan; last=nan; lastv=nan
  if [ -f "$out/$name.csv" ]; then
    first=$(awk -F, 'NR == 2 {print $10}' "$out/$name.csv")
    last=$(awk -F, 'NR > 1 && $10 != "nan" {v = $10; m = $11} END {print v}' "$out/$name.csv")
    lastv=$(awk -F, 'NR > 1 && $10 != "nan" {m = $11} END {print m}' "$out/$name.csv")
  fi
  echo "$name,$task,$steps,$first,$last,$lastv,$feas,$total" >> "$summary.tmp"
done
mv "$summary.tmp" "$summary"
cat "$summary"
