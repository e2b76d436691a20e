#!/usr/bin/env bash
# GPU call (2026-12-25, session 12): the factored GPU parity tests, then the warp projector's phase clock.
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
W=$PWD/gpu-out; mkdir -p $W/scenes
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version,clocks.max.sm --format=csv,noheader)" | tee $OUT/host.txt
cd $D/build
timeout 200 ./tests/dgcs_tests --gtest_filter='GpuNnParity.*:GpuBatchedProjector.*' 2>&1 | grep -E "^\[ *(OK|FAILED|PASSED|SKIPPED) |tests ran|FAILED" | tee $OUT/tests.txt
for prec in double float; do
timeout 150 ./bench/bench_batched --gpu on --gpu-precision $prec --precision $prec --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy \
  --latency-seeds 1000 --latency-reps 3 --phases --scene-dir $W/scenes --json $OUT/phases_$prec.json 2>&1 | grep -E "^latency|bench_batched:" | cut -c1-1500
done
echo "total $SECONDS s"
