#!/usr/bin/env bash
# GPU call (2026-12-25, session 12): the warp kernel's stop rule (stop_after_converged) and the
# cooperative evaluation's cycles by block family.
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
W=$PWD/gpu-out; mkdir -p $W/scenes
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version,clocks.max.sm --format=csv,noheader)" | tee $OUT/host.txt
cd $D/build
timeout 150 ./tests/dgcs_tests --gtest_filter='GpuBatchedProjector.*-*Cli*:*Dataset*' 2>&1 | grep -E '^\[ *(OK|FAILED|PASSED)|stop rule|Failure|seed [0-9]' | head -60 | tee $OUT/tests.txt
summ() { python3 -c "
import sys,json
for l in sys.stdin:
  if not l.startswith('latency'): print(l.strip()[:300]); continue
  t,js=l.split(': ',1); r=json.loads(js)
  print(t, r['seeds'], 'cpu16', round(r['cpu_batched_ms'],2), r['cpu_batched_certified'])
  for k,v in r['kernels'].items():
    ph=v.get('phases',{}); print('  ',k, round(v['gpu_ms_median'],2), v['gpu_certified'], 'stop', v.get('stop_after'), {a:round(b,3) for a,b in ph.items() if isinstance(b,float) and not a.startswith('total')})
    fam=sorted(ph.get('eval_by_family',{}).items(), key=lambda kv:-kv[1])
    if fam: print('     ', ', '.join('%s %.3f'%kv for kv in fam[:14]))
"; }
timeout 120 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 1000 --latency-reps 3 \
  --latency-kernels warp --latency-stop-after 1 --phases --scene-dir $W/scenes --json $OUT/stop1000.json 2>&1 | grep -E "^latency|bench_batched:" | summ
for L in 16 64; do
timeout 60 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds $L --latency-reps 21 \
  --latency-kernels warp --latency-stop-after 1 --scene-dir $W/scenes --json $OUT/stop$L.json 2>&1 | grep -E "^latency|bench_batched:" | summ
done
echo "total $SECONDS s"
