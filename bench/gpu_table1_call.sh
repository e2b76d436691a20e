#!/usr/bin/env bash
# One GPU-machine call for issue 13's Table 1 (and the GPU checks beside it), as prepared on
# 2026-12-24 (that session's only started machine was taken back mid-call):
#   1. bench_batched's projector latency A/B on an idle GPU (warp, thread, warp-lane-eval; 1000 seeds);
#   2. under CUDA MPS: bench/gpu_table1.sh (train + eval of the four variants x SEEDS) with the GPU
#      tests (Gpu*, DataParallel*, NnCli.Replicas*) beside it.
# Prepare here (the carry must stay under 64 MiB; ~39 MB):
#   rm -rf .devbuild-gpu && scripts/device-bundle.sh .devbuild-gpu build tests/dgcs_tests apps/dgcs \
#     bench/bench_trials bench/bench_batched && tar -czf .devcarry/bundle.tgz .devbuild-gpu
#   (cd DIR_ABOVE_DATA && tar -czf $REPO/.devcarry/t1data.tgz data)   # the Table 1 dataset, 11 MB
# (the dataset: bench/results/table1_pick-place_4000_baselines_dev-machine_2core_2026-12-22/README.md;
# .devcarry/ ignored through .git/info/exclude), then run(command="bash bench/gpu_table1_call.sh",
# carry=[".devcarry"], timeout_s=600). Environment: as gpu_table1.sh (SEEDS, STEPS, TRAIN_S, EVAL_N,
# EVAL_S), BENCH_S, REPS, TESTS_S, FILTER. Measured on 2026-12-24 (H200): the A/B 66 s; eight
# trainings reach 3000 (joint) / 2500 (factored) steps in 300 s; ten evaluations at n 4000 with
# 2 threads each did not finish in 150 s (one takes ~360 CPU-s with the generator on the CPU; four
# factored ones with the generator on the GPU and 4 threads each took 135 s), hence TRAIN_S 230,
# EVAL_S 260.
set -u
tar xzf .devcarry/bundle.tgz
G=$PWD/gpu-out; mkdir -p $G/t1; tar xzf .devcarry/t1data.tgz -C $G/t1
D=$PWD/.devbuild-gpu
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
export DGCS_CLI=$D/build/apps/dgcs
export DGCS_NCCL_LIBRARY=$(python3 -c 'import nvidia.nccl as m; print(list(m.__path__)[0])' 2>/dev/null)/lib/libnccl.so.2
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader); nccl $DGCS_NCCL_LIBRARY" | tee $OUT/host.txt
(cd $D/build && timeout ${BENCH_S:-75} ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy \
   --latency-seeds 1000 --latency-reps ${REPS:-5} --scene-dir $G/scenes --json $OUT/gpu_latency.json 2>&1 | grep -E "^latency|bench_batched:" | cut -c1-900)
echo "bench done at $SECONDS s"
nvidia-cuda-mps-control -d
(cd $D/build && timeout ${TESTS_S:-300} ./tests/dgcs_tests --gtest_filter="${FILTER:-Gpu*:DataParallel*:NnCli.Replicas*}" \
   > $OUT/gpu_tests.txt 2>&1; echo "rc $? at $SECONDS s" >> $OUT/gpu_tests.txt) &
MPS_RUNNING=1 STAGES="${STAGES:-train eval}" SEEDS="${SEEDS:-0 1}" STEPS=${STEPS:-3000} TRAIN_S=${TRAIN_S:-230} EVAL_N=${EVAL_N:-4000} EVAL_S=${EVAL_S:-260} \
  WALL_S=$(( ${WALL_S:-575} - SECONDS )) bash bench/gpu_table1.sh $D $G/t1/data
wait
echo quit | nvidia-cuda-mps-control
grep -E "^\[  (FAILED|PASSED|SKIPPED) |^rc " $OUT/gpu_tests.txt | head -40
echo "total $SECONDS s"
