#!/usr/bin/env bash
# GPU call 1 (2026-12-25, session 14): the gathered assembly of J^T J (warp::assemble_gather) and
# the occupancy cache and the kernels split by task: every GPU projector and CLI test (the two tests changed last session among
# them); the gathered against the scatter assembly at 1000 seeds and 16 seeds (20 instances); ncu at 2048 seeds; then
# the CPU training step against PyTorch on this host; the Ipopt pool against the GPU and the CPU batched projector on the same 2048 seeds per task.
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
export DGCS_CLI=$D/build/apps/dgcs
W=$PWD/gpu-out; mkdir -p $W/scenes
echo "$(nproc) CPUs; $(nvidia-smi --query-gpu=name,driver_version,clocks.max.sm --format=csv,noheader)" | tee $OUT/host.txt
cd $D/build
timeout 240 ./tests/dgcs_tests --gtest_filter='GpuBatchedProjector.*:GpuCli.*' > $W/tests_full.txt 2>&1
echo "tests rc $?"
grep -E '^\[ *(OK|FAILED|PASSED|SKIPPED) ' $W/tests_full.txt | tee $OUT/tests.txt
grep -E 'warps a problem|evaluate_warp .* warps|gathered|stop rule' $W/tests_full.txt | tee -a $OUT/tests.txt
grep -E 'Failure' -A4 $W/tests_full.txt | head -60 | tee -a $OUT/tests.txt
echo "tests done $SECONDS s"
summ() { python3 -c "
import sys,json
for l in sys.stdin:
  if not l.startswith('latency'): print(l.strip()[:300]); continue
  t,js=l.split(': ',1); r=json.loads(js)
  print(t, r['seeds'], 'cpu16', round(r['cpu_batched_ms'],2), r['cpu_batched_certified'])
  for k,v in r['kernels'].items():
    sa=v.get('stop_after'); ph=v.get('phases',{})
    print('  ',k, 'W', v.get('warps_per_problem'), round(v['gpu_ms_median'],2), v['gpu_certified'], 'stop', (round(sa['gpu_ms_median'],2), sa['gpu_certified']) if sa else None, {a:round(b,3) for a,b in ph.items() if isinstance(b,float) and not a.startswith('total')}, ph.get('total_cycles_mean'))
  o=r.get('first_over_scenes',{})
  if o: print('   first over scenes', {k:(v['warps_per_problem'],round(v['median_ms'],2),round(v['p95_ms'],2),v['scenes_without_certified']) if 'warps_per_problem' in v else v for k,v in o.items() if isinstance(v,dict)})
"; }
timeout 90 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 1000 \
  --latency-kernels warp,warp-scatter,warp-scatter-w1,warp-w1 --latency-reps 5 --phases --scene-dir $W/scenes --json $OUT/gather1000.json 2>&1 | grep -E "^latency|bench_batched:" | summ
timeout 200 ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --difficulty easy --latency-seeds 16 --latency-reps 5 \
  --latency-kernels warp,warp-scatter --latency-stop-after 1 --latency-scenes 20 --scene-dir $W/scenes --json $OUT/gather16_20scenes.json 2>&1 | grep -E "^latency|bench_batched:" | summ
echo "latency done $SECONDS s"
# ncu of one warp-kernel launch at one warp a problem in the throughput regime (2048 seeds: ~1.3 waves on 132 SMs)
N=$W/ncu; mkdir -p $N
timeout 150 ncu --section SpeedOfLight --section Occupancy --section LaunchStats --section WarpStateStats --section SchedulerStats \
  --section MemoryWorkloadAnalysis --section ComputeWorkloadAnalysis --kernel-name regex:project_kernel --launch-skip 1 --launch-count 1 \
  -o $N/prof ./bench/bench_batched --gpu on --workers 16 --scenes 1 --seeds 8 --no-ipopt --tasks handover --difficulty easy \
  --latency-seeds 2048 --latency-kernels warp-w1 --latency-reps 1 --scene-dir $W/scenes > $N/ncu.log 2>&1
echo "ncu rc $?"; tail -3 $N/ncu.log
ncu --import $N/prof.ncu-rep --page details --print-units base > $OUT/ncu_handover2048_w1.txt 2>&1
grep -E "Duration|Achieved Occupancy|Registers Per|Compute \(SM\) Throughput|Memory Throughput|Warp Cycles Per Issued|Theoretical Occupancy|Block Limit|Issue Slots|No Eligible" $OUT/ncu_handover2048_w1.txt | head -40 | cut -c1-160
# issue 11: dgcs's CPU step (AVX-512 kernels vs the AVX ones, same binary) against PyTorch's on this host's CPU
R=$(cd $D/.. && pwd)
for m in avx512 avx; do
  if [ $m = avx ]; then export DGCS_NN_SIMD=avx; else unset DGCS_NN_SIMD; fi
  DGCS_BENCH_BATCH=64 DGCS_BENCH_MAX_THREADS=16 timeout 100 ./bench/bench_nn --benchmark_filter='NnTrainStep/threads:(1|16)/|NnGeneratorForward/threads:(1|16)/' \
    --benchmark_out=$W/bench_nn_$m.json --benchmark_out_format=json > /dev/null 2>&1
  echo "bench_nn $m rc $?"
done
unset DGCS_NN_SIMD
PYTHONUNBUFFERED=1 timeout 100 python3 $R/bench/torch_cpu_step.py 16 64 3 3 > $W/torch_cpu.log 2>&1; echo "torch rc $?"
(cd $W && tar czf $OUT/cpu_step.tgz bench_nn_*.json torch_cpu.log)
python3 -c "
import json,glob
for f in sorted(glob.glob('$W/bench_nn_*.json')):
  for b in json.load(open(f))['benchmarks']: print(f.split('/')[-1], b['name'], round(b['real_time'],1), b['time_unit'])
"; grep -v '^#' $W/torch_cpu.log | head -8 | cut -c1-300
echo "cpu step done $SECONDS s"
# the same 2048 Rand seeds of one easy instance through every projector (Ipopt pool on 16 processes, CPU batched 16 threads, GPU, both hybrids)
for t in pick-place handover assembly; do
  timeout 150 ./bench/bench_batched --gpu on --workers 16 --tasks $t --scenes 1 --seeds 2048 --difficulty easy --scene-dir $W/scenes \
    --json $W/same2048_$t.json 2>&1 | grep -E "scene 1:|bench_batched:" | cut -c1-300
  echo "$t done $SECONDS s"
  (cd $W && tar czf $OUT/same2048.tgz same2048_*.json)
done
echo "total $SECONDS s"
