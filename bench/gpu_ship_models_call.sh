#!/usr/bin/env bash
# One GPU-machine call for issue 14's shipped Handover and Assembly models: scripts/retrain-model.sh
# for both tasks at once under CUDA MPS (DEVICE=cuda: training on the GPU; the trials' Ipopt pool on
# the CPU cores, split between the two), on datasets made beforehand (the ones the script makes:
# PROBLEMS x 2 training solutions and the 30 fresh seed-2 instances), carried in .devcarry.
# Prepare here (.devcarry/ is ignored through .git/info/exclude; the carry stays under 64 MiB):
#   rm -rf .devbuild-gpu && scripts/device-bundle.sh .devbuild-gpu build tests/dgcs_tests apps/dgcs \
#     bench/bench_trials bench/bench_batched && tar -czf .devcarry/bundle.tgz .devbuild-gpu
#   (cd WORK && tar -czf $REPO/.devcarry/ship-data.tgz retrain-handover retrain-assembly)
#     where WORK/retrain-TASK/{data,test30} were made as scripts/retrain-model.sh makes them
# then run(command="bash bench/gpu_ship_models_call.sh", carry=[".devcarry"], timeout_s=600).
# Results in $OUT (at most 8 files come back): retrain_TASK.log, checkpoint_TASK.safetensors (the
# trained checkpoint, whether or not the trials finished; `dgcs model strip` makes the shipped file),
# ship_logs.tgz (train logs, trial JSONs, tables, the cards models/TASK.md of each task whose model
# beat its untrained control (retrain-model.sh's rule), the first-feasible JSONs).
# Then, with FIRST=1 (default) and the cores free again: the time to an instance's first feasible
# sample, per task, for the new model (else the shipped one) and Rand, with bench_trials
# --first-feasible 16 --first-feasible-projector ipopt|hybrid|gpu (all cores as workers or threads).
# Environment: TASKS ("handover assembly"), PROBLEMS (900), STEPS (5000), REPEATS (3), WALL_S (570),
#   DATA_PROJECTOR (ipopt: the one the carried datasets were made with), FIRST (1), FIRST_TASKS
#   ("pick-place $TASKS"; a task not retrained here uses its shipped model and reads
#   W/retrain-TASK/test30 from ship-data.tgz), FIRST_RUNS ("deep:ipopt deep:hybrid rand:ipopt
#   rand:hybrid": seeder:projector), FIRST_RESERVE_S (130: the seconds kept for it).
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
W=$PWD/gpu-out/ship; mkdir -p "$W"; tar xzf .devcarry/ship-data.tgz -C "$W"
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
tasks=${TASKS:-handover assembly}
n=$(echo $tasks | wc -w)
per=$(( $(nproc) / n ))
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader); $per threads and workers per task" | tee "$OUT/host.txt"
nvidia-cuda-mps-control -d
for task in $tasks; do
  rm -f "models/$task.safetensors" "models/$task.md"  # this copy of the checkout: what comes back is this call's
  (BUILD=$D/build DEVICE=cuda DATA_PROJECTOR=${DATA_PROJECTOR:-ipopt} PROBLEMS=${PROBLEMS:-900} STEPS=${STEPS:-5000} THREADS=$per WORKERS=$per REPEATS=${REPEATS:-3} \
     timeout $(( ${WALL_S:-570} - SECONDS - ${FIRST_RESERVE_S:-130} )) bash scripts/retrain-model.sh "$task" "$W/retrain-$task" > "$OUT/retrain_$task.log" 2>&1
   echo "rc $? at $SECONDS s" >> "$OUT/retrain_$task.log") &
done
wait
echo quit | nvidia-cuda-mps-control
for task in $tasks; do
  tail -3 "$OUT/retrain_$task.log"
  [ -f "models/$task.md" ] && cp "models/$task.md" "$W/retrain-$task/card.md"
  # the trained checkpoint (~10 MB), so that trials cut off by the call's limit can be rerun elsewhere
  [ -f "$W/retrain-$task/model.safetensors" ] && cp "$W/retrain-$task/model.safetensors" "$OUT/checkpoint_$task.safetensors"
done
if [ "${FIRST:-1}" = 1 ]; then
  for task in ${FIRST_TASKS:-pick-place $tasks}; do
    w=$W/retrain-$task
    model=$w/model.safetensors  # this call's, else the shipped one
    [ -f "$model" ] || model=$PWD/models/$task.safetensors
    for run in ${FIRST_RUNS:-deep:ipopt deep:hybrid rand:ipopt rand:hybrid}; do
      seeder=${run%%:*} proj=${run##*:}
      [ $(( ${WALL_S:-570} - SECONDS )) -gt 25 ] || { echo "first feasible: no time left for $task $run"; continue; }
      extra=(--seeder "$seeder")
      [ "$seeder" = deep ] && extra=(--seeder deep --model "$model" --device cuda)
      timeout $(( ${WALL_S:-570} - SECONDS - 15 )) $D/build/bench/bench_trials --data "$w/test30" "${extra[@]}" --trials 1 \
        --repeats 1 --workers $(nproc) --first-feasible 16 --first-feasible-projector "$proj" \
        --json "$w/first_${seeder}_$proj.json" > "$w/first_${seeder}_$proj.log" 2>&1
      echo "first feasible $task $seeder $proj: rc $? $(grep 'first feasible:' "$w/first_${seeder}_$proj.log")"
    done
  done
fi
(cd "$W" && tar -czf "$OUT/ship_logs.tgz" $(ls -d retrain-*/{train.log,train.csv,table.md,train_seconds,card.md,trials_*.json,trials_*.log,first_*.json,first_*.log} 2> /dev/null))
ls -la "$OUT"
echo "total $SECONDS s"
