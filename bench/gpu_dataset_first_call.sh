#!/usr/bin/env bash
# One GPU-machine call: (1) a 4000-instance training set made with `dgcs dataset generate --projector
# gpu` end to end (issue 15's dataset item; issue 14's larger training set), after a same-machine
# A/B of the projectors on a 320-instance slice (gpu vs batched --rounds on the 16 cores); (2) the
# time to an instance's first feasible sample (issue 14) per task, for the model and for Rand, with
# bench_trials --first-feasible 16 --first-feasible-projector ipopt|hybrid|gpu.
# Prepare here (.devcarry/ is ignored through .git/info/exclude):
#   .devcarry/bundle.tgz (see bench/gpu_ship_models_call.sh), .devcarry/ship-data.tgz holding
#   retrain-TASK/test30 (30 fresh instances per task), .devcarry/model_TASK.safetensors for tasks
#   without a shipped model.
# then run(command="bash bench/gpu_dataset_first_call.sh", carry=[".devcarry"], timeout_s=600).
# Environment: DATA_TASK (handover), DATA_PROBLEMS (4000), DATA_CAP_S (300), AB (1), FIRST_TASKS
#   ("pick-place handover assembly"), WALL_S (570).
# Results in $OUT: host.txt, data.tgz (the dataset, if complete), data_ab.txt, first.tgz, call logs.
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
W=$PWD/gpu-out/first; mkdir -p "$W"; tar xzf .devcarry/ship-data.tgz -C "$W"
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
dgcs=$D/build/apps/dgcs
n=$(nproc)
echo "$n CPUs; $(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader)" | tee "$OUT/host.txt"
task=${DATA_TASK:-handover}
if [ "${AB:-1}" = 1 ]; then
  for proj in gpu batched; do
    extra=(); [ $proj = batched ] && extra=(--rounds)
    t0=$SECONDS
    timeout 120 $dgcs dataset generate --task $task --problems 320 --solutions 2 --test-problems 4 --test-solutions 2 \
      --projector $proj "${extra[@]}" --workers $n --progress log --progress-every 30 --out "$W/ab-$proj" > "$W/ab-$proj.log" 2>&1
    echo "A/B $task 320 instances --projector $proj: rc $? in $((SECONDS - t0)) s; $(tail -1 "$W/ab-$proj.log" | cut -c1-300)" | tee -a "$OUT/data_ab.txt"
  done
fi
t0=$SECONDS
timeout ${DATA_CAP_S:-300} $dgcs dataset generate --task $task --problems ${DATA_PROBLEMS:-4000} --solutions 2 --test-problems 4 \
  --test-solutions 2 --projector gpu --workers $n --progress log --progress-every 30 --out "$W/data-$task-gpu" > "$W/data.log" 2>&1
rc=$?
echo "dataset $task ${DATA_PROBLEMS:-4000} instances --projector gpu: rc $rc in $((SECONDS - t0)) s; $(tail -1 "$W/data.log" | cut -c1-300)" | tee -a "$OUT/data_ab.txt"
cp "$W/data.log" "$OUT/data.log"
[ $rc = 0 ] && (cd "$W" && tar -czf "$OUT/data.tgz" "data-$task-gpu")
for t in ${FIRST_TASKS:-pick-place handover assembly}; do
  w=$W/retrain-$t
  model=$PWD/models/$t.safetensors
  [ -f "$model" ] || model=$PWD/.devcarry/model_$t.safetensors
  for run in deep:ipopt deep:hybrid deep:gpu rand:ipopt rand:hybrid rand:gpu; do
    seeder=${run%%:*} proj=${run##*:}
    [ $(( ${WALL_S:-570} - SECONDS )) -gt 25 ] || { echo "first feasible: no time left for $t $run"; continue; }
    extra=(--seeder "$seeder")
    [ "$seeder" = deep ] && extra=(--seeder deep --model "$model" --device cuda)
    timeout $(( ${WALL_S:-570} - SECONDS - 15 )) $D/build/bench/bench_trials --data "$w/test30" "${extra[@]}" --trials 1 \
      --repeats 1 --workers $n --first-feasible 16 --first-feasible-projector "$proj" \
      --json "$w/first_${seeder}_$proj.json" > "$w/first_${seeder}_$proj.log" 2>&1
    echo "first feasible $t $seeder $proj: rc $? $(grep 'first feasible:' "$w/first_${seeder}_$proj.log")" | tee -a "$OUT/first.txt"
  done
done
(cd "$W" && tar -czf "$OUT/first.tgz" $(ls -d retrain-*/first_* ab-*.log 2> /dev/null))
ls -la "$OUT"
echo "total $SECONDS s"
