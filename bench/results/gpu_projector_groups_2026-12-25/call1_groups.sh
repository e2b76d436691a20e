#!/usr/bin/env bash
# GPU call (2026-12-25, session 13): warp groups (BatchedOptions::gpu_warps_per_problem): the GPU
# projector tests (the new WarpGroupsTakeTheOneWarpSteps and the review of the collision helpers),
# then the latency of 16 / 64 / 1000 seeds by warps per problem, with the stop rule.
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
export DGCS_CLI=$D/build/apps/dgcs
W=$PWD/gpu-out; mkdir -p $W/scenes
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version,clocks.max.sm --format=csv,noheader)" | tee $OUT/host.txt
cd $D/build
timeout 240 ./tests/dgcs_tests --gtest_filter='GpuBatchedProjector.*:GpuCli.*' 2>&1 | grep -E '^\[ *(OK|FAILED|PASSED|SKIPPED)|stop rule|Failure|warps|Expected|Which is|actual|seed [0-9]' | head -150 > $OUT/tests.txt
head -80 $OUT/tests.txt
summ() { python3 -c "
import sys,json
for l in sys.stdin:
  if not l.startswith('latency'): print(l.strip()[:300]); continue
  t,js=l.split(': ',1); r=json.loads(js)
  print(t, r['seeds'], 'cpu16', round(r['cpu_batched_ms'],2), r['cpu_batched_certified'])
  for k,v in r['kernels'].items():
    ph=v.get('phases',{}); sa=v.get('stop_after')
    print('  ',k, 'W', v.get('warps_per_problem'), round(v['gpu_ms_median'],2), v['gpu_certified'], 'stop', (round(sa['gpu_ms_median'],2), sa['gpu_certified']) if sa else None, {a:round(b,3) for a,b in ph.items() if isinstance(b,float) and not a.startswith('total')}, ph.get('total_cycles_mean'))
"; }
timeout 100 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 16 --latency-reps 21 \
  --latency-kernels warp,warp-w1,warp-w2,warp-w4,warp-w8 --latency-stop-after 1 --scene-dir $W/scenes --json $OUT/groups16.json 2>&1 | grep -E "^latency|bench_batched:" | summ
timeout 100 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 16 --latency-reps 1 \
  --latency-kernels warp-w1,warp-w4 --phases --scene-dir $W/scenes --json $OUT/groups16_phases.json 2>&1 | grep -E "^latency|bench_batched:" | summ
timeout 100 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 64 --latency-reps 7 \
  --latency-kernels warp-w1,warp-w2,warp-w4,warp-w8 --latency-stop-after 1 --scene-dir $W/scenes --json $OUT/groups64.json 2>&1 | grep -E "^latency|bench_batched:" | summ
timeout 150 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 16 --latency-reps 5 \
  --latency-kernels warp,warp-w1,warp-w4,warp-w8 --latency-stop-after 1 --latency-scenes 30 --scene-dir $W/scenes --json $OUT/groups16_30scenes.json 2>&1 | grep -E "^latency|bench_batched:" > $W/s30.txt
python3 -c "
import json
d=json.load(open('$OUT/groups16_30scenes.json'))
for t,r in d['latency'].items():
  o=r.get('first_over_scenes',{})
  print('first over 30 scenes', t, {k:(v['warps_per_problem'],round(v['median_ms'],2),round(v['p95_ms'],2),v['scenes_without_certified']) if 'warps_per_problem' in v else v for k,v in o.items() if isinstance(v,dict)})
"
timeout 150 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 1000 --latency-reps 3 \
  --latency-kernels warp,warp-w2,warp-serial-eval --latency-stop-after 1 --phases --scene-dir $W/scenes --json $OUT/groups1000.json 2>&1 | grep -E "^latency|bench_batched:" | summ
echo "total $SECONDS s"
