#!/usr/bin/env bash
set -u
T=/work/main/build/bench/bench_trials
M=/work/main/models
for task in assembly handover; do
  if [ $task = assembly ]; then D=(--data asm200 --pool /work/runs/ship4k/assembly-data); p=asm; else D=(--data /work/runs/ho-retune/mid035/data); p=ho; fi
  for s in rand-data deep rand; do
    case $s in deep) e=(--seeder deep --model $M/$task.safetensors);; *) e=(--seeder $s);; esac
    $T "${D[@]}" "${e[@]}" --rank-from ${RANK_FROM:-100} --trials 10 --repeats 1 --workers 2 --json ${p}_${s}_rank.json > ${p}_${s}_rank.log 2>&1
    echo "$task $s rank rc $? $(date +%T) $(python3 -c "import json; r=json.load(open('${p}_${s}_rank.json')); print(r['mean_trials'], r['solved_within_trials_mean'], r['per_seed_success_rate'], r['wall_s'], r['rank_s'])")"
  done
done
