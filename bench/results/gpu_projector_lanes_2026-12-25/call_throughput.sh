#!/usr/bin/env bash
# GPU call (2026-12-25, session 12): the GPU projector with the searches over the lanes (kWarp)
# after the object rows' loop split: 1000-seed latency (warp vs warp-serial-eval, phases), the
# 16384-seed throughput (warp vs thread vs CPU batched, 16 threads), and the Ipopt pool's
# throughput on 4 x 64 seeds per task (bench_batched's main mode) in the same call.
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
W=$PWD/gpu-out; mkdir -p $W/scenes
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version,clocks.max.sm --format=csv,noheader)" | tee $OUT/host.txt
cd $D/build
summ() { python3 -c "
import sys,json
for l in sys.stdin:
  if not l.startswith('latency'): print(l.strip()[:300]); continue
  t,js=l.split(': ',1); r=json.loads(js)
  print(t, r['seeds'], 'cpu16', round(r['cpu_batched_ms'],1), r['cpu_batched_certified'])
  for k,v in r['kernels'].items():
    ph=v.get('phases',{}); print('  ',k, round(v['gpu_ms_median'],1), v['gpu_certified'], {a:round(b,3) for a,b in ph.items() if not a.startswith('total')}, ph.get('total_cycles_mean'), ph.get('total_cycles_max'))
"; }
timeout 120 ./tests/dgcs_tests --gtest_filter='GpuBatchedProjector.Evaluation*' 2>&1 | grep -E '^\[ *(OK|FAILED|PASSED)|evaluate_warp|warp ' | tee $OUT/tests.txt
timeout 150 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 1000 --latency-reps 5 \
  --latency-kernels warp,warp-serial-eval --phases --scene-dir $W/scenes --json $OUT/lat1000.json 2>&1 | grep -E "^latency|bench_batched:" | summ
timeout 200 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 16384 --latency-reps 1 \
  --latency-kernels warp,thread --scene-dir $W/scenes --json $OUT/lat16k.json 2>&1 | grep -E "^latency|bench_batched:" | summ
timeout 200 ./bench/bench_batched --gpu on --workers 16 --scenes 4 --seeds 64 --difficulty easy --scene-dir $W/scenes --json $OUT/pool.json 2>&1 | \
  grep -E "^(pick-place|handover|assembly) " | cut -c1-900
echo "total $SECONDS s"
