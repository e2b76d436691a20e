#!/usr/bin/env bash
# GPU call (2026-12-25): ncu of the GPU projector's kernels (issue 15): warp, thread, warp-lane-eval
# on 1000 Rand seeds of one pick-place instance (bench_batched's latency mode).
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
W=$PWD/gpu-out/ncu; mkdir -p $W
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader); $(ncu --version | tail -1)" | tee $OUT/host.txt
cd $D/build
timeout 60 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --tasks pick-place --difficulty easy \
  --latency-seeds 1000 --latency-reps 3 --scene-dir $W/scenes 2>&1 | grep -E "^latency|bench_batched:" | cut -c1-600 | tee $OUT/plain.txt
timeout 400 ncu --set basic --section MemoryWorkloadAnalysis --section WarpStateStats --kernel-name regex:project_kernel --launch-count 12 \
  -o $W/prof ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --tasks pick-place --difficulty easy \
  --latency-seeds 1000 --latency-reps 1 --scene-dir $W/scenes > $W/ncu.log 2>&1
echo "ncu rc $?"; tail -5 $W/ncu.log
ncu --import $W/prof.ncu-rep --csv --page details > $OUT/prof_details.csv 2> $OUT/import.err
ncu --import $W/prof.ncu-rep --page details --print-units base > $OUT/prof_details.txt 2>> $OUT/import.err
grep -E "project_kernel|Duration|Achieved Occupancy|Registers Per|Compute \(SM\) Throughput|Memory Throughput|Warp Cycles Per Issued|Block Size|Grid Size|Theoretical Occupancy" $OUT/prof_details.txt | head -150 | cut -c1-160
echo "total $SECONDS s"
