#!/usr/bin/env bash
# Makes, on the GPU machine's CPU cores, the datasets bench/gpu_train_eval.sh reads: per task a
# hard-preset training set DATA_DIR/data-<task> (seed 0) and 30 fresh benchmark instances
# DATA_DIR/test30-<task> (the test split of a dataset made with --seed 2: scenes no training set of
# seed 0 has).
#   bench/gpu_datasets.sh SLIM_TREE DATA_DIR
# Environment: TASKS (all three), PROBLEMS (300), SOLUTIONS (2), WORKERS (online CPUs),
# CAP_S (wall-clock cap per training set, s; 200). A set cut by its cap is left unfinished and
# gpu_train_eval.sh then refuses it (its log says so); the summary line per set gives its rate.
set -u
D=$(cd "${1:?usage: gpu_datasets.sh SLIM_TREE DATA_DIR}" && pwd) || exit 2
mkdir -p "${2:?DATA_DIR}" && data=$(cd "$2" && pwd) || exit 2
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
dgcs=$D/build/apps/dgcs
workers=${WORKERS:-$(nproc)}
for task in ${TASKS:-pick-place handover assembly}; do
  t0=$(date +%s)
  timeout "${CAP_S:-200}" "$dgcs" dataset generate --task "$task" --problems "${PROBLEMS:-300}" \
    --solutions "${SOLUTIONS:-2}" --test-problems 4 --test-solutions 2 --workers "$workers" --progress log \
    --progress-every 30 --out "$data/data-$task" > "$data/data-$task.log" 2>&1
  rc=$?
  t1=$(date +%s)
  timeout 120 "$dgcs" dataset generate --task "$task" --problems 1 --solutions 1 --test-problems 30 \
    --test-solutions 1 --seed 2 --workers "$workers" --progress log --out "$data/test30-$task" \
    > "$data/test30-$task.log" 2>&1
  rc2=$?
  echo "dataset $task: rc $rc in $((t1 - t0)) s; test30 rc $rc2 in $(( $(date +%s) - t1 )) s;" \
       "$(tail -1 "$data/data-$task.log" | cut -c1-300)"
done
