#!/usr/bin/env bash
set -u
T=/work/runs/expbin/build/bench/bench_trials
M=/work/main/models
run() {  # name data-args... -- seeder args
  local name=$1; shift
  $T "$@" --trials 10 --repeats 1 --workers 2 --json $name.json > $name.log 2>&1
  echo "$name rc $? $(date +%T) $(python3 -c "import json; r=json.load(open('$name.json')); print(r['mean_trials'], r['solved_within_trials_mean'], round(r['per_seed_success_rate'],3), round(r['wall_s'],1), r['train_solutions'])" 2>&1 | tail -1)"
}
run asm_deep-rd_rank_pool2000 --data asm200 --pool /work/runs/ship4k/assembly-data --pool-rows 2000 --seeder deep --model $M/assembly.safetensors --rand-data-share 0.5 --rank-from 100
run ho_deep-rd_rank_shippool --data /work/runs/ho-retune/mid035/data --pool /work/runs/ship/retrain-handover/data --pool-rows 2000 --seeder deep --model $M/handover.safetensors --rand-data-share 0.5 --rank-from 100
run ho_rand-data_shippool --data /work/runs/ho-retune/mid035/data --pool /work/runs/ship/retrain-handover/data --pool-rows 2000 --seeder rand-data
run asm_rand-data_pool2000 --data asm200 --pool /work/runs/ship4k/assembly-data --pool-rows 2000 --seeder rand-data
