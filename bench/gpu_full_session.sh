#!/usr/bin/env bash
# One whole GPU-machine call (a fresh machine costs minutes, so the steps that need one go together):
#   1. the training and benchmark datasets on 12 of the CPU cores (bench/gpu_datasets.sh), while
#   2. the GPU parity tests run (bench/gpu_session.sh, FILTER default Gpu*);
#   3. the GPU benchmarks (training step vs PyTorch's, constraints), on an otherwise idle machine;
#   4. GPU training and the trials benchmark on the fresh instances (bench/gpu_train_eval.sh).
# Every step has its own time cap so that the call ends inside the device's 10-minute limit, and the
# logs are packed into few files ($OUT takes 8).
#   run(command="tar xzf .devcarry/bundle.tgz && bash bench/gpu_full_session.sh .devbuild-gpu", carry=[".devcarry"])
# Environment: PROBLEMS/SOLUTIONS/CAP_S (datasets), PARITY_S (200), FILTER, TRAIN_S (100), STEPS, TASKS,
# STAGES (default "data parity bench train": the steps to run; "cpubench": dgcs's CPU training step and
# generator forward against PyTorch's on the CPU, bench_nn vs bench/torch_cpu_step.py).
set -u
D=${1:?usage: gpu_full_session.sh SLIM_TREE}
repo=$PWD
out=${OUT:-$repo/gpu-out}
mkdir -p "$out"
stages=" ${STAGES:-data parity bench train} "
data=/tmp/dgcs-data
t0=$(date +%s)
stamp() { echo "--- $1 at $(( $(date +%s) - t0 )) s"; }
if [[ $stages == *" data "* ]]; then
  (WORKERS=${DATA_WORKERS:-12} bash bench/gpu_datasets.sh "$D" "$data" > "$out/datasets.log" 2>&1) &
fi
if [[ $stages == *" parity "* ]]; then
  stamp parity
  SAN=0 BENCH=0 PARITY_S=${PARITY_S:-200} bash bench/gpu_session.sh "$D" 2>&1
fi
wait
stamp datasets
cat "$out/datasets.log" 2> /dev/null
if [[ $stages == *" cpubench "* ]]; then  # dgcs's CPU step vs PyTorch's on the CPU, same machine, same call
  stamp cpubench
  (cd "$D/build" && DGCS_BENCH_BATCH=64 DGCS_BENCH_MAX_THREADS=16 timeout 150 ./bench/bench_nn \
    --benchmark_filter='NnTrainStep|NnGeneratorForward' --benchmark_repetitions=3 \
    --benchmark_out="$out/bench_nn_cpu.json" --benchmark_out_format=json 2>&1 | grep -E "median|Nn" | tail -20)
  PYTHONUNBUFFERED=1 timeout 150 python3 bench/torch_cpu_step.py 16 64 3 3 2>&1 | tee "$out/torch_cpu.log"
fi
if [[ $stages == *" bench "* ]]; then
  stamp bench
  SAN=0 PARITY=0 BENCH=1 bash bench/gpu_session.sh "$D" 2>&1 | grep -vE "^\s*$" | tail -60
fi
if [[ $stages == *" train "* ]]; then
  stamp train
  REPEATS=${REPEATS:-1} TRAIN_S=${TRAIN_S:-100} timeout "${TRAIN_EVAL_S:-240}" bash bench/gpu_train_eval.sh "$D" "$data" "$data" 2>&1 | tail -30
  for f in "$data"/*.log; do [ -f "$f" ] && cp "$f" "$out/"; done
fi
stamp pack
(cd "$out" && ls *.log *.json gpu.txt 2> /dev/null | tar -czf logs.tgz -T - && ls *.log *.json gpu.txt 2> /dev/null | xargs rm -f)
ls -la "$out"
