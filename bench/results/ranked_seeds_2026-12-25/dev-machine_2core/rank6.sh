#!/usr/bin/env bash
set -u
T=/work/runs/expbin/build/bench/bench_trials
M=/work/main/models
run() { local name=$1; shift
  $T "$@" --trials 10 --repeats 3 --workers 2 --json $name.json > $name.log 2>&1
  echo "$name rc $? $(date +%T) $(python3 -c "import json; r=json.load(open('$name.json')); print(r['mean_trials'], r['mean_trials_std_over_repeats'], r['solved_within_trials_mean'], round(r['per_seed_success_rate'],3), r['train_solutions'])" 2>&1 | tail -1)"
}
D=(--data /work/runs/t1/data --pool-rows 2000)
run pp30_deep-mix "${D[@]}" --seeder deep --model $M/pick-place.safetensors --rand-share 0.5
run pp30_deep-rd_rank "${D[@]}" --seeder deep --model $M/pick-place.safetensors --rand-data-share 0.5 --rank-from 100
run pp30_rand-data "${D[@]}" --seeder rand-data
run pp30_rand-data_rank "${D[@]}" --seeder rand-data --rank-from 100
