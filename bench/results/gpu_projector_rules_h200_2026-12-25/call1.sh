#!/usr/bin/env bash
# GPU call 1 (2026-12-25, session 15; the rules of session 14): after the rules (gathered assembly from 4 warps, auto's warp
# kernel past the capacity on pick-place and assembly): the tests that look at them, the 1000-seed
# latency (auto now scatters at 2 warps) and auto at 16384 and 2048 seeds.
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
export DGCS_CLI=$D/build/apps/dgcs
W=$PWD/gpu-out; mkdir -p $W/scenes
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version,clocks.max.sm --format=csv,noheader)" | tee $OUT/host.txt
cd $D/build
timeout 100 ./tests/dgcs_tests --gtest_filter='GpuBatchedProjector.ControlAndChunks:GpuBatchedProjector.GatheredAssembly*:GpuBatchedProjector.DoubleMatches*:GpuBatchedProjector.WarpGroups*' > $W/tests_full.txt 2>&1
echo "tests rc $?"
grep -E '^\[ *(OK|FAILED|PASSED|SKIPPED) |gathered assembly|Failure' -A2 $W/tests_full.txt | head -40 | tee $OUT/tests.txt
timeout 60 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 1000 \
  --latency-kernels warp,warp-scatter --latency-reps 3 --scene-dir $W/scenes --json $OUT/rule1000.json 2>&1 | grep -E "^latency" | cut -c1-600
timeout 60 ./bench/bench_batched --gpu on --workers 16 --tasks pick-place,assembly --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 2048 \
  --latency-kernels warp,thread --latency-reps 1 --scene-dir $W/scenes --json $OUT/rule2048.json 2>&1 | grep -E "^latency" | cut -c1-600
timeout 150 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 16384 \
  --latency-kernels warp,thread --latency-reps 1 --scene-dir $W/scenes --json $OUT/rule16k.json 2>&1 | grep -E "^latency" | cut -c1-600
echo "total $SECONDS s"
timeout 120 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 2048 --no-ipopt --difficulty easy \
  --scene-dir $W/scenes --json $OUT/main2048.json > $W/main2048.txt 2>&1; echo "main rc $?"
tail -30 $W/main2048.txt | cut -c1-300
echo "total $SECONDS s"
