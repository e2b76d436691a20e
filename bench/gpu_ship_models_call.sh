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
# Results in $OUT: models/TASK.{safetensors,md} for each task whose model beat its untrained control
# (retrain-model.sh's rule), retrain_TASK.log, ship_logs.tgz (train logs, trial JSONs, tables),
# checkpoint_TASK.safetensors (the trained checkpoint, whether or not the trials finished).
# Environment: TASKS ("handover assembly"), PROBLEMS (900), STEPS (5000), REPEATS (3), WALL_S (570).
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
  (BUILD=$D/build DEVICE=cuda PROBLEMS=${PROBLEMS:-900} STEPS=${STEPS:-5000} THREADS=$per WORKERS=$per REPEATS=${REPEATS:-3} \
     timeout $(( ${WALL_S:-570} - SECONDS - 20 )) bash scripts/retrain-model.sh "$task" "$W/retrain-$task" > "$OUT/retrain_$task.log" 2>&1
   echo "rc $? at $SECONDS s" >> "$OUT/retrain_$task.log") &
done
wait
echo quit | nvidia-cuda-mps-control
mkdir -p "$OUT/models"
for task in $tasks; do
  tail -3 "$OUT/retrain_$task.log"
  [ -f "models/$task.md" ] && cp "models/$task.safetensors" "models/$task.md" "$OUT/models/"
  # the trained checkpoint too (~10 MB), so that trials cut off by the call's limit can be rerun elsewhere
  [ -f "$W/retrain-$task/model.safetensors" ] && cp "$W/retrain-$task/model.safetensors" "$OUT/checkpoint_$task.safetensors"
done
(cd "$W" && tar -czf "$OUT/ship_logs.tgz" $(ls -d retrain-*/{train.log,train.csv,table.md,train_seconds,trials_*.json,trials_*.log} 2> /dev/null))
ls -la "$OUT" "$OUT/models"
echo "total $SECONDS s"
