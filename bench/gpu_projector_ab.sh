#!/usr/bin/env bash
# A/B of the GPU batched projector in one GPU-machine call: bench_batched's latency run (L Rand
# seeds of one instance, seeds to certified solutions) with the tree's libraries ("after") and
# with a baseline build of libdgcs_kernels.so + libdgcs_projection.so (BEFORE_DIR, found first
# through LD_LIBRARY_PATH), for 1000 seeds and for a large batch; then (NCU=1) Nsight Compute on
# the new kernel for Pick-and-Place at 1000 seeds. Output: $OUT/projector_ab.log (+ ncu_projector.txt).
#   run(command="tar xzf .devcarry/bundle.tgz && BEFORE_DIR=$PWD/.devcarry/before bash bench/gpu_projector_ab.sh .devbuild-gpu", carry=[".devcarry"])
# Environment: TASKS (pick-place,handover,assembly), SIZES ("1000 16384"), REPS (5), PRESET (easy), NCU (1).
set -u
D=${1:?usage: gpu_projector_ab.sh SLIM_TREE}
repo=$PWD
out=${OUT:-$repo/gpu-out}
mkdir -p "$out"
export LD_LIBRARY_PATH=$repo/$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
before=${BEFORE_DIR:?BEFORE_DIR: a folder with the baseline libdgcs_kernels.so and libdgcs_projection.so}
cd "$D/build" || exit 2
b=$PWD
nvidia-smi --query-gpu=name --format=csv,noheader | tee "$out/projector_ab.log"
for L in ${SIZES:-1000 16384}; do
  for v in before after; do
    if [ $v = before ]; then lp=$before:$b/core/projection:$b/core:$b/cpu:$b/scenes:$LD_LIBRARY_PATH; else lp=$LD_LIBRARY_PATH; fi
    LD_LIBRARY_PATH=$lp timeout 200 ./bench/bench_batched --gpu on --tasks "${TASKS:-pick-place,handover,assembly}" --workers 16 \
      --scenes 1 --seeds 8 --no-ipopt --difficulty "${PRESET:-easy}" --latency-seeds "$L" --latency-reps "${REPS:-5}" \
      --scene-dir "$out/scenes" 2>&1 | grep -E "^latency|bench_batched:" | sed "s/^latency/$v $L latency/" | cut -c1-400
  done
done | tee -a "$out/projector_ab.log"
if [ "${NCU:-1}" = 1 ]; then
  # launches: the main run's GPU projector (8 seeds; --no-ipopt: no hybrid), the latency warm-up, then the timed call
  timeout 200 ncu --kernel-name regex:project_kernel --launch-skip 2 --launch-count 1 --section SpeedOfLight --section Occupancy \
    --section LaunchStats --section MemoryWorkloadAnalysis --section WarpStateStats ./bench/bench_batched --gpu on --tasks pick-place \
    --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty "${PRESET:-easy}" --latency-seeds 1000 --latency-reps 1 \
    --scene-dir "$out/scenes" > "$out/ncu_projector.txt" 2>&1
  echo "ncu rc $?"
  grep -E "Duration|Grid Size|Block Size|Achieved Occupancy|Registers|Local|L1/TEX Hit|L2 Hit|Memory Throughput|DRAM Through|Stall|Compute \(SM\)" \
    "$out/ncu_projector.txt" | head -40
fi
