#!/usr/bin/env bash
# GPU call (2026-12-25, session 12): the pair searches' centres dealt to the lanes (self and
# arm-arm rows); the GPU tests with the CLI's; the 1000- and 16-seed latency with the stop rule.
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
export DGCS_CLI=$D/build/apps/dgcs
W=$PWD/gpu-out; mkdir -p $W/scenes
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version,clocks.max.sm --format=csv,noheader)" | tee $OUT/host.txt
cd $D/build
timeout 200 ./tests/dgcs_tests --gtest_filter='GpuBatchedProjector.*:GpuCli.*' 2>&1 | grep -E '^\[ *(OK|FAILED|PASSED|SKIPPED)|stop rule|Failure|warp .* seeds' | head -60 | tee $OUT/tests.txt
summ() { python3 -c "
import sys,json
for l in sys.stdin:
  if not l.startswith('latency'): print(l.strip()[:300]); continue
  t,js=l.split(': ',1); r=json.loads(js)
  print(t, r['seeds'], 'cpu16', round(r['cpu_batched_ms'],2), r['cpu_batched_certified'])
  for k,v in r['kernels'].items():
    ph=v.get('phases',{}); print('  ',k, round(v['gpu_ms_median'],2), v['gpu_certified'], 'stop', v.get('stop_after'), {a:round(b,3) for a,b in ph.items() if isinstance(b,float) and not a.startswith('total')}, ph.get('total_cycles_mean'))
    fam=sorted(ph.get('eval_by_family',{}).items(), key=lambda kv:-kv[1])
    if fam: print('     ', ', '.join('%s %.3f'%kv for kv in fam[:8]))
"; }
timeout 150 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 1000 --latency-reps 3 \
  --latency-kernels warp,warp-serial-eval --latency-stop-after 1 --phases --scene-dir $W/scenes --json $OUT/final1000.json 2>&1 | grep -E "^latency|bench_batched:" | summ
timeout 60 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 16 --latency-reps 21 \
  --latency-kernels warp --latency-stop-after 1 --scene-dir $W/scenes --json $OUT/final16.json 2>&1 | grep -E "^latency|bench_batched:" | summ
echo "total $SECONDS s"
