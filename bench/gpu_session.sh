#!/usr/bin/env bash
# One GPU-machine call: the GPU parity tests, compute-sanitizer memcheck of them, and the GPU
# benchmarks (dgcs's training step vs PyTorch's in the same call; constraint throughput).
# Runs from the repository root on the GPU machine, on a slim tree made by scripts/device-bundle.sh:
#   run(command="bash bench/gpu_session.sh .devbuild-gpu", carry=[".devbuild-gpu"])
# Environment: PARITY=0 skips the parity tests (FILTER: their gtest filter, default Gpu*; PARITY_S: their time cap,
# default 200 s), SAN=0 memcheck, BENCH=0 the benchmarks. Logs go to $OUT (or ./gpu-out).
set -u
D=$(cd "${1:?usage: gpu_session.sh SLIM_TREE}" && pwd)
repo=$PWD
out=${OUT:-$repo/gpu-out}
mkdir -p "$out"
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$out/gpu.txt"
nproc >> "$out/gpu.txt"
cd "$D/build"
export DGCS_CLI=$D/build/apps/dgcs  # the CLI tests run this copy (tests/cli_runner.h)
if [ "${PARITY:-1}" = 1 ]; then
echo "=== parity tests"
timeout "${PARITY_S:-200}" ./tests/dgcs_tests --gtest_filter="${FILTER:-Gpu*}" > "$out/parity.log" 2>&1
echo "parity rc $?"
grep -E "^\[  (FAILED|PASSED) |^\[ RUN|^\[       OK|Failure|expected|Which is" "$out/parity.log" | grep -v "^\[ RUN" | tail -60
grep -E "^  parity|adam:|captured|SEED|^  held-out|^  seeds" "$out/parity.log" | cut -c1-220 | head -60
fi
if [ "${SAN:-1}" = 1 ]; then
  echo "=== memcheck"
  timeout 100 compute-sanitizer --tool memcheck --leak-check full --error-exitcode 9 ./tests/dgcs_tests \
    --gtest_filter='GpuNnParity.*:-GpuNnParity.FiveTrainingStepsDefaultModel' > "$out/memcheck.log" 2>&1
  echo "memcheck rc $?"
  grep -E "ERROR SUMMARY|LEAK SUMMARY|PASSED|FAILED|Invalid" "$out/memcheck.log" | head -20
fi
if [ "${BENCH:-1}" = 1 ]; then
  echo "=== bench: dgcs training step"
  timeout 100 ./bench/bench_nn_gpu 30 2>&1 | tee "$out/bench_dgcs.log"
  echo "=== bench: PyTorch training step"
  (cd "$repo" && PYTHONUNBUFFERED=1 timeout 100 python3 bench/torch_gan_step.py 30 2>&1) | tee "$out/bench_torch.log"
  if [ -x ./bench/bench_constraints ]; then
    echo "=== bench: constraints"
    timeout 40 ./bench/bench_constraints --benchmark_min_time=0.2 --benchmark_filter='Gpu|Cuda|Batch' \
      > "$out/bench_constraints.log" 2>&1
    tail -25 "$out/bench_constraints.log"
  fi
fi
