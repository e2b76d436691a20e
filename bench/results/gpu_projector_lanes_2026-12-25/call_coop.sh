#!/usr/bin/env bash
# GPU call (2026-12-25, session 12): the collision searches over the warp's lanes (kWarp) against
# lane 0 alone (warp-serial-eval): bits (GpuBatchedProjector.*), then latency and phases.
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
W=$PWD/gpu-out; mkdir -p $W/scenes
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version,clocks.max.sm --format=csv,noheader)" | tee $OUT/host.txt
cd $D/build
timeout 200 ./tests/dgcs_tests --gtest_filter='GpuBatchedProjector.*-*Cli*:*Dataset*' 2>&1 | grep -E '^\[ *(OK|FAILED|PASSED)|evaluate_warp|warp|Failure' | head -80 | tee $OUT/tests.txt
for prec in double ${PRECS:-}; do
timeout 200 ./bench/bench_batched --gpu on --gpu-precision $prec --precision $prec --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy \
  --latency-seeds ${LAT:-1000} --latency-reps 3 --phases --scene-dir $W/scenes --json $OUT/coop_$prec.json 2>&1 | grep -E "^latency|bench_batched:" | \
  python3 -c "
import sys,json
for l in sys.stdin:
  if not l.startswith('latency'): print(l.strip()); continue
  t,js=l.split(': ',1); r=json.loads(js)
  print(t, 'cpu16', round(r['cpu_batched_ms'],1), r['cpu_batched_certified'])
  for k,v in r['kernels'].items():
    ph=v.get('phases',{}); print('  ',k, round(v['gpu_ms_median'],1), v['gpu_certified'], {a:round(b,3) for a,b in ph.items() if not a.startswith('total')}, ph.get('total_cycles_mean'), ph.get('total_cycles_max'))
"
done
echo "total $SECONDS s"
