#!/usr/bin/env bash
# 10 repeats on the 200 fresh handover instances: the new dgcs sample default (the shipped model +
# the shipped pool at 0.5, ranked from 100) against Rand Data from the same pool
set -u
T=/work/runs/expbin/build/bench/bench_trials
M=/work/main/models
D=(--data /work/runs/ho-retune/mid035/data --pool /work/runs/ship/retrain-handover/data --pool-rows 2000)
for s in deep-rd rand-data; do
  case $s in deep-rd) e=(--seeder deep --model $M/handover.safetensors --rand-data-share 0.5 --rank-from 100);; *) e=(--seeder rand-data);; esac
  $T "${D[@]}" "${e[@]}" --trials 10 --repeats 10 --workers 2 --json ho10_$s.json > ho10_$s.log 2>&1
  echo "ho10 $s rc $? $(date +%T) $(python3 -c "import json; r=json.load(open('ho10_$s.json')); print(r['mean_trials'], r['mean_trials_std_over_repeats'], r['solved_within_trials_mean'])" 2>&1 | tail -1)"
done
