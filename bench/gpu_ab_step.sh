#!/usr/bin/env bash
# A/B of the CUDA training step and generator on one GPU, in one call: bench_nn_gpu with the
# kernels library of a change (the tree's) and with a baseline build of that library (BEFORE_DIR,
# a folder holding libdgcs_kernels.so, found first through LD_LIBRARY_PATH: the programs' RUNPATH
# yields to it), alternated REPS times so that drift of the machine hits both; then PyTorch's step
# on the same GPU. Output: JSON lines tagged "before"/"after" in $OUT/ab_step.log.
#   run(command="tar xzf .devcarry/bundle.tgz && BEFORE_DIR=$PWD/.devcarry/before bash bench/gpu_ab_step.sh .devbuild-gpu", carry=[".devcarry"])
set -u
D=${1:?usage: gpu_ab_step.sh SLIM_TREE}
repo=$PWD
out=${OUT:-$repo/gpu-out}
mkdir -p "$out"
export LD_LIBRARY_PATH=$repo/$D/devlibs:${LD_LIBRARY_PATH:-}
before=${BEFORE_DIR:?BEFORE_DIR: a folder with the baseline libdgcs_kernels.so}
cd "$D/build" || exit 2
for rep in $(seq 1 "${REPS:-2}"); do
  for v in before after; do
    # the baseline library's own RUNPATH ($ORIGIN/../core...) does not resolve from BEFORE_DIR: name the tree's folders
    b=$PWD
    if [ $v = before ]; then lp=$before:$b/core/projection:$b/core:$b/cpu:$b/scenes:$LD_LIBRARY_PATH; else lp=$LD_LIBRARY_PATH; fi
    LD_LIBRARY_PATH=$lp timeout 120 ./bench/bench_nn_gpu "${STEPS:-20}" "${BATCHES:-64,256,1024}" 2>&1 | sed "s/^{/{\"variant\": \"$v\", \"rep\": $rep, /"
  done
done | tee "$out/ab_step.log"
(cd "$repo" && PYTHONUNBUFFERED=1 timeout 100 python3 bench/torch_gan_step.py 30 2>&1) | tee -a "$out/ab_step.log"
