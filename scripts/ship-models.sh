#!/usr/bin/env bash
# Turns a finished bench/train_all_tasks.sh run into the shipped models: for each task,
# models/<task>.safetensors (the trained generator and critic without the optimizer state: `dgcs
# model strip`) and models/<task>.md (the model card: data, settings, training log, the measured
# projected-seed success against the untrained control, where and how long it trained).
# Usage: scripts/ship-models.sh RUN_DIR [DGCS] [MACHINE_TEXT]
#   RUN_DIR: the OUT_DIR of bench/train_all_tasks.sh (summary.csv, *.safetensors, *.train.log, data-*)
#   MACHINE_TEXT: where the run ran (for the card), e.g. "GPU machine's 16 CPU cores (Intel Xeon)"
# Retrain and ship in one go (the README): bench/train_all_tasks.sh RUN && scripts/ship-models.sh RUN
# SHIP_TASKS (default "pick-place handover assembly"): which tasks' models to ship.
set -euo pipefail
run=${1:?usage: ship-models.sh RUN_DIR [DGCS] [MACHINE_TEXT]}
here=$(cd "$(dirname "$0")/.." && pwd)
dgcs=${2:-$here/build/apps/dgcs}
machine=${3:-$(uname -n), $(nproc) CPUs}
[ -f "$run/summary.csv" ] || { echo "ship-models.sh: $run/summary.csv not found: run bench/train_all_tasks.sh first" >&2; exit 1; }
mkdir -p "$here/models"
for pair in pp-standard-rows:pick-place handover:handover assembly:assembly; do
  name=${pair%%:*}; task=${pair##*:}
  case " ${SHIP_TASKS:-pick-place handover assembly} " in *" $task "*) ;; *) continue ;; esac
  ck="$run/$name.safetensors"
  [ -f "$ck" ] || { echo "ship-models.sh: $ck not found" >&2; exit 1; }
  tmp="$here/models/.$task.safetensors.tmp"
  "$dgcs" model strip --in "$ck" --out "$tmp" > /dev/null
  row=$(grep "^$name," "$run/summary.csv")
  ctl=$(grep "^untrained-$task," "$run/summary.csv" || true)
  info=$("$dgcs" model info "$tmp" | sed "s|$tmp|models/$task.safetensors|")
  manifest="$run/data-$task/manifest.json"
  card="$here/models/.$task.md.tmp"
  {
    echo "# Shipped model: $task"
    echo
    echo "The joint generator G(z, tau) of docs/nn.md for the $task task, trained by"
    echo "\`bench/train_all_tasks.sh\` and stripped of its optimizer state by \`scripts/ship-models.sh\`."
    echo "\`dgcs sample --scene S.json\` uses it when no \`--model\` is given."
    echo
    echo "## What it is"
    echo '```'
    echo "$info"
    echo '```'
    echo
    echo "## Data"
    echo "A dataset of \`dgcs dataset generate --task $task\` (the default difficulty preset):"
    echo '```'
    python3 -c "import json,sys; m=json.load(open(sys.argv[1])); print(json.dumps({k: m[k] for k in m if k not in ('shards',)}, indent=1)[:1500])" "$manifest" 2>/dev/null || echo "(manifest not readable)"
    echo '```'
    echo
    echo "## Measured (bench/train_all_tasks.sh summary.csv; the untrained control is the same architecture after 1 step)"
    echo "run,task,steps,heldout_sq_step0,heldout_sq_end,heldout_median_maxviol_end,projected_feasible,seeds"
    echo "$row"
    [ -n "$ctl" ] && echo "$ctl"
    echo
    echo "projected_feasible / seeds: seeds of the model on the held-out test scenes, projected with Ipopt"
    echo "(max_iter 150), feasible within 1e-6."
    echo
    echo "## Training"
    echo "Trained on: $machine. The train log's last lines:"
    echo '```'
    tail -n 4 "$run/$name.train.log"
    echo '```'
    echo
    echo "Retrain: \`bench/train_all_tasks.sh RUN && scripts/ship-models.sh RUN\` (sizes: the script's environment)."
  } > "$card"
  mv "$tmp" "$here/models/$task.safetensors"
  mv "$card" "$here/models/$task.md"
  echo "ship-models.sh: models/$task.safetensors ($(stat -c %s "$here/models/$task.safetensors") bytes), models/$task.md"
done
