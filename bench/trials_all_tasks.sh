#!/usr/bin/env bash
# The trials-to-solve benchmark (paper, section 6.4, Fig. 6) for every task, Rand Data and Rand
# seeders: per task a dataset (N train instances x K solutions: the Rand Data pool; M test
# instances), then bench_trials on its test split.
#   bench/trials_all_tasks.sh DGCS_BIN_DIR OUT_DIR [N K M REPEATS WORKERS DIFFICULTY TASKS]
# DIFFICULTY: the scene preset (hard, the default, or easy); TASKS: a space-separated list
# (default "pick-place handover assembly"). Environment: SEEDERS (default "rand-data rand") picks
# the seeders benchmarked.
# DGCS_BIN_DIR holds `dgcs` and `bench_trials`. Results: OUT_DIR/trials_<task>_<seeder>.json.
set -euo pipefail
usage="usage: trials_all_tasks.sh DGCS_BIN_DIR OUT_DIR [N K M REPEATS WORKERS DIFFICULTY TASKS]"
bin=${1:?$usage}
out=${2:?$usage}
n=${3:-200}; k=${4:-2}; m=${5:-50}; repeats=${6:-3}; workers=${7:-$(nproc)}; difficulty=${8:-hard}
tasks=${9:-pick-place handover assembly}
seeders=${SEEDERS:-rand-data rand}
mkdir -p "$out"
for task in $tasks; do
  data=$(mktemp -d)/ds
  t0=$(date +%s)
  "$bin/dgcs" dataset generate --task "$task" --problems "$n" --solutions "$k" --test-problems "$m" \
    --test-solutions 1 --workers "$workers" --shard-size 64 --difficulty "$difficulty" --out "$data" --quiet
  echo "$task ($difficulty): dataset of $n x $k + $m test instances in $(( $(date +%s) - t0 )) s"
  for seeder in $seeders; do
    "$bin/bench_trials" --data "$data" --seeder "$seeder" --difficulty "$difficulty" --trials 10 --repeats "$repeats" \
      --workers "$workers" --json "$out/trials_${task}_${difficulty}_${seeder}.json" > /dev/null
    python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(r['task'], r['seeder'], 'solved', round(r['solved_within_trials_mean'],3), 'mean trials', round(r['mean_trials'],2), '+-', round(r['mean_trials_std_over_instances'],2), '(over instances)', 'per-seed', round(r['per_seed_success_rate'],3), 'wall', round(r['wall_s'],1), 's')" "$out/trials_${task}_${difficulty}_${seeder}.json"
  done
  rm -rf "$(dirname "$data")"
done
