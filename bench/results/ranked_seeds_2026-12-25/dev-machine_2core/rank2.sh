#!/usr/bin/env bash
set -u
T=/work/runs/expbin/build/bench/bench_trials
M=/work/main/models
run() {  # name task args...
  local name=$1 task=$2; shift 2
  if [ $task = assembly ]; then D=(--data asm200 --pool /work/runs/ship4k/assembly-data); else D=(--data /work/runs/ho-retune/mid035/data); fi
  $T "${D[@]}" "$@" --trials 10 --repeats 1 --workers 2 --json $name.json > $name.log 2>&1
  echo "$name rc $? $(date +%T) $(python3 -c "import json; r=json.load(open('$name.json')); print(r['mean_trials'], r['solved_within_trials_mean'], round(r['per_seed_success_rate'],3), round(r['wall_s'],1), round(r['rank_s'],2))" 2>&1 | tail -1)"
}
run asm_deep-rd_rank assembly --seeder deep --model $M/assembly.safetensors --rand-data-share 0.5 --rank-from 100
run ho_rand-data_rank handover --seeder rand-data --rank-from 100
run ho_deep-rd_rank handover --seeder deep --model $M/handover.safetensors --rand-data-share 0.5 --rank-from 100
run ho_deep_rank handover --seeder deep --model $M/handover.safetensors --rank-from 100
run ho_rand-data handover --seeder rand-data
run asm_deep-rd assembly --seeder deep --model $M/assembly.safetensors --rand-data-share 0.5
