#!/usr/bin/env bash
# GPU call 2 (2026-12-25, session 13): warp groups with the merit on warp 0 (the one-warp bits
# whatever W) and auto 8 / 4 / 2 / 1: every GPU projector and CLI test, then the first feasible of
# 16 seeds over 30 instances and the 1000-seed latency (auto against one warp, same call).
set -u
R=$PWD
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
export DGCS_CLI=$D/build/apps/dgcs
W=$PWD/gpu-out; mkdir -p $W/scenes
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version,clocks.max.sm --format=csv,noheader)" | tee $OUT/host.txt
cd $D/build
timeout 300 ./tests/dgcs_tests --gtest_filter='GpuBatchedProjector.*:GpuCli.*' > $W/tests_full.txt 2>&1
echo "tests rc $?"
grep -E '^\[ *(OK|FAILED|PASSED|SKIPPED) ' $W/tests_full.txt | tee $OUT/tests.txt
grep -E 'warps a problem|evaluate_warp .* warps|stop rule' $W/tests_full.txt | tee -a $OUT/tests.txt
grep -E 'Failure' -A3 $W/tests_full.txt | head -40 | tee -a $OUT/tests.txt
summ() { python3 -c "
import sys,json
for l in sys.stdin:
  if not l.startswith('latency'): print(l.strip()[:300]); continue
  t,js=l.split(': ',1); r=json.loads(js)
  print(t, r['seeds'], 'cpu16', round(r['cpu_batched_ms'],2), r['cpu_batched_certified'])
  for k,v in r['kernels'].items():
    sa=v.get('stop_after')
    print('  ',k, 'W', v.get('warps_per_problem'), round(v['gpu_ms_median'],2), v['gpu_certified'], 'stop', (round(sa['gpu_ms_median'],2), sa['gpu_certified']) if sa else None)
  o=r.get('first_over_scenes',{})
  if o: print('   first over scenes', {k:(v['warps_per_problem'],round(v['median_ms'],2),round(v['p95_ms'],2),v['scenes_without_certified']) if 'warps_per_problem' in v else v for k,v in o.items() if isinstance(v,dict)})
"; }
timeout 150 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 16 --latency-reps 5 \
  --latency-kernels warp,warp-w1,warp-w8 --latency-stop-after 1 --latency-scenes 30 --scene-dir $W/scenes --json $OUT/final16_30scenes.json 2>&1 | grep -E "^latency|bench_batched:" | summ
timeout 150 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 1000 --latency-reps 5 \
  --latency-kernels warp,warp-w1,warp-serial-eval --latency-stop-after 1 --scene-dir $W/scenes --json $OUT/final1000.json 2>&1 | grep -E "^latency|bench_batched:" | summ
echo "total $SECONDS s"
# the first feasible sample per instance with the generator (bench_trials, 30 fresh hard instances, 16 seeds, GPU projector)
mkdir -p $W/t30 && tar xzf $R/.devcarry/t30.tgz -C $W/t30
for t in pick-place handover assembly; do
  for sd in rand deep; do
    extra=(--seeder $sd); [ $sd = deep ] && extra=(--seeder deep --model $R/models/$t.safetensors --device cuda)
    timeout 60 ./bench/bench_trials --data $W/t30/test30-$t "${extra[@]}" --trials 1 --repeats 1 --workers 16 --first-feasible 16 \
      --first-feasible-projector gpu --json $W/first_${t}_${sd}_gpu.json > $W/first_${t}_$sd.log 2>&1
    echo "first feasible $t $sd gpu: rc $? $(grep 'first feasible:' $W/first_${t}_$sd.log)"
  done
done
(cd $W && tar czf $OUT/first.tgz first_*.json first_*.log)
echo "total $SECONDS s"
