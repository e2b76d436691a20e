#!/usr/bin/env bash
# Data-parallel scaling (issue 16): `dgcs train --gpus N` at a batch of BATCH_PER_GPU rows per GPU
# (weak scaling, the issue's setting: 1024), N = 1, 2, 4, 8 up to the GPUs present, and
# `dgcs sample --gpus N` seeds/s for one scene. Each training rate is (S2 - S1) / (t(S2) - t(S1)):
# two runs of S1 and S2 steps, so the start (data upload, NCCL set-up, the first uncaptured
# step) cancels. Efficiency = rate(N) / rate(1) (the same per-GPU batch: 1.0 is perfect).
#   bench/gpu_scaling.sh SLIM_TREE DATA_DIR [SCENE.json]
# Env: BATCH_PER_GPU (1024), S1 (20), S2 (120), GPUS ("1 2 4 8"), SAMPLE_N (262144), OUT ($PWD/gpu-out/out)
# libnccl: DGCS_NCCL_LIBRARY, else the one PyTorch ships (nvidia-nccl), else libnccl.so.2.
# Writes $OUT/gpu_scaling.json (one object per line) and prints a table.
set -u
D=$(cd "${1:?usage: gpu_scaling.sh SLIM_TREE DATA_DIR [SCENE]}" && pwd) || exit 2
data=$(cd "${2:?DATA_DIR}" && pwd) || exit 2
scene=${3:-}
out=${OUT:-$PWD/gpu-out/out}
mkdir -p "$out"
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
export NCCL_NVLS_ENABLE=0
if [ -z "${DGCS_NCCL_LIBRARY:-}" ]; then
  p=$(python3 -c 'import nvidia.nccl as m; print(list(m.__path__)[0])' 2>/dev/null)
  [ -n "$p" ] && [ -f "$p/lib/libnccl.so.2" ] && export DGCS_NCCL_LIBRARY=$p/lib/libnccl.so.2
fi
dgcs=$D/build/apps/dgcs
bpg=${BATCH_PER_GPU:-1024}
s1=${S1:-20}
s2=${S2:-120}
# the GPUs this process sees (CUDA_VISIBLE_DEVICES), as dgcs counts them
present=$(python3 -c 'import torch; print(torch.cuda.device_count())' 2>/dev/null || nvidia-smi -L 2>/dev/null | wc -l)
gpu=$(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null | head -1)
json=$out/gpu_scaling.json
: > "$json"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "host: $(nproc) CPUs, $present x $gpu; batch $bpg per GPU; steps $s1 and $s2; NCCL ${DGCS_NCCL_LIBRARY:-libnccl.so.2}"
rate1=""
for n in ${GPUS:-1 2 4 8}; do
  [ "$n" -le "$present" ] || { echo "gpus $n: skipped ($present present)"; continue; }
  secs=()
  for s in "$s1" "$s2"; do
    rm -f "$tmp/m.safetensors"
    t0=$(date +%s.%N)
    "$dgcs" train --data "$data" --out "$tmp/m.safetensors" --gpus "$n" --batch $((bpg * n)) --steps "$s" --eval-every 0 \
      --save-every 1000000 --print-every 1000000 > "$tmp/train-$n-$s.log" 2>&1 || { echo "gpus $n: train failed"; tail -5 "$tmp/train-$n-$s.log"; continue 2; }
    t1=$(date +%s.%N)
    secs+=("$(echo "$t1 - $t0" | bc -l)")
  done
  rate=$(echo "($s2 - $s1) / (${secs[1]} - ${secs[0]})" | bc -l)
  [ -z "$rate1" ] && rate1=$rate
  eff=$(echo "$rate / $rate1" | bc -l)
  printf 'train  gpus %d  batch %6d  %.2f steps/s  %.3g rows/s  efficiency %.3f\n' "$n" $((bpg * n)) "$rate" "$(echo "$rate * $bpg * $n" | bc -l)" "$eff"
  printf '{"bench":"train","gpu":"%s","gpus":%d,"batch":%d,"steps_per_s":%.4f,"efficiency":%.4f,"t_s1":%.3f,"t_s2":%.3f}\n' \
    "$gpu" "$n" $((bpg * n)) "$rate" "$eff" "${secs[0]}" "${secs[1]}" >> "$json"
  if [ -n "$scene" ]; then
    "$dgcs" sample --model "$tmp/m.safetensors" --scene "$scene" --gpus "$n" --n "${SAMPLE_N:-262144}" --out "$tmp/s.npz" > "$tmp/sample-$n.log" 2>&1 &&
      python3 - "$tmp/s.npz" "$gpu" "$n" >> "$json" <<'PY'
import json, sys
import numpy as np
s = json.loads(np.load(sys.argv[1])["summary"].tobytes())
print(json.dumps({"bench": "sample", "gpu": sys.argv[2], "gpus": int(sys.argv[3]), "n": s.get("n_seeds"),
                  "generator_ms": s.get("generator_ms"),
                  "seeds_per_s": (s.get("n_seeds", 0) / (s["generator_ms"] / 1000)) if s.get("generator_ms") else None}))
PY
    tail -1 "$json"
  fi
done
