#!/usr/bin/env bash
# The paper's Table 1 experiment (issue 13) on one GPU machine, in one or two calls: the four
# variants (Big NN = the joint model, Structure NN = the factored one, each with beta 0 and with
# the analytic term, beta 10) x the training seeds, trained side by side on one GPU under CUDA MPS,
# then `dgcs evaluate` of every model on the dataset's test split (seeds and batched projections).
#   bench/gpu_table1.sh SLIM_TREE DATA_DIR
# SLIM_TREE: made by scripts/device-bundle.sh (build/apps/dgcs). DATA_DIR: a pick-place dataset
# with a test split whose stored solutions are the reference sets (dgcs dataset generate
# --test-solutions R).
# Environment:
#   STATE     where checkpoints and logs live ($PWD/gpu-out/table1: an ignored folder of the
#             checkout, kept on a warm machine between calls, so a second call resumes)
#   STAGES    "train eval" (default), "train" or "eval"
#   STEPS     each model's steps (5000); TRAIN_S the wall-clock cap of this call's training (500 s):
#             `timeout` cuts it, the last checkpoint (--save-every 250) counts, the next call resumes
#   SEEDS     training seeds ("0 1 2"); VARIANTS ("joint:0 joint:10 factored:0 factored:10", model:beta, or
#             model:beta:opt for a factored model of another sampling order, e.g. factored:10:p,q1,t,q2, or
#             with the second phase from step S, e.g. factored:10:sp1000)
#   EVAL_N    seeds per test instance in evaluate (4000, the paper's); EVAL_INSTANCES (30)
#   EVAL_WORKERS batched-projector threads per evaluate (2; all models are evaluated at once);
#             EVAL_S a wall-clock cap per evaluate (150 s: a model cut there has no JSON, the rest do)
#   WALL_S    the script's own budget (570 s): every stage's cap is cut to the time left
# Exit status: 0 when every model and baseline has its result, 1 otherwise (the status file says which).
#   DEVICE    cuda (cpu for a smoke test of this script); TRAIN_ARGS more `dgcs train` options
#   BASELINES evaluated beside the models in the eval stage ("rand rand-data": `--seeder`, no model)
#   TRIALS_DATA a dataset whose test split are fresh instances: with the stage "trials", bench_trials
#             (Fig. 6: 10 trials, TRIALS_REPEATS repeats, Ipopt pool of all cores) for the model
#             TRIALS_MODEL (joint-b10-s0) alone and mixed with Rand at 0.5, and Rand Data (pool: DATA_DIR),
#             each capped at TRIALS_S (60 s)
# Results in $OUT: table1_status.txt (the steps each model reached, the GPU), table1_logs.tgz (train
# logs and CSVs), table1_eval.tgz (one evaluate JSON per model) and table1_models_joint_b<beta>.tgz
# (the joint models, stripped; the factored ones, 12.6 MB each, do not fit the 64 MiB that come back).
set -u
D=$(cd "${1:?usage: gpu_table1.sh SLIM_TREE DATA_DIR}" && pwd) || exit 2
data=$(cd "${2:?DATA_DIR}" && pwd) || exit 2
out=${OUT:-$PWD/gpu-out/out}
state=${STATE:-$PWD/gpu-out/table1}
mkdir -p "$out" "$state/models" "$state/logs" "$state/eval"
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
dgcs=$D/build/apps/dgcs
stages=${STAGES:-train eval}
steps=${STEPS:-5000}
train_s=${TRAIN_S:-500}
seeds=${SEEDS:-0 1 2}
variants=${VARIANTS:-joint:0 joint:10 factored:0 factored:10}
eval_n=${EVAL_N:-4000}
eval_instances=${EVAL_INSTANCES:-30}
eval_workers=${EVAL_WORKERS:-2}
eval_s=${EVAL_S:-150}
trials_s=${TRIALS_S:-60}
device=${DEVICE:-cuda}
read -r -a train_args <<< "${TRAIN_ARGS:-}"
status=$out/table1_status.txt
# WALL_S: the whole script's wall-clock budget (570 s: a GPU-machine call ends at 600); every
# stage's timeout is cut to what is left, and a stage with less than a minute left is skipped
deadline=$(( $(date +%s) + ${WALL_S:-570} ))
left() { local l=$(( deadline - $(date +%s) - ${1:-0} )); [ "$l" -gt 0 ] && echo "$l" || echo 1; }
cap() { local l; l=$(left "${2:-0}"); [ "$1" -lt "$l" ] && echo "$1" || echo "$l"; }  # min(want, time left - reserve)
failed=0
gpu=$(nvidia-smi --query-gpu=name --format=csv,noheader 2>&1 | head -1)
echo "host: $(nproc) CPUs, $gpu; stages: $stages; steps $steps, train cap $train_s s" | tee "$status"

# CUDA MPS lets the processes' kernels run at once (one process launches too little to fill the
# GPU: 4 joint trainings took 16.7 s under MPS against 32.5 s without, H200).
# MPS_RUNNING=1: the caller started the daemon (other work shares the GPU) and stops it.
mps=0
if [ "${MPS_RUNNING:-0}" = 1 ]; then
  echo "MPS: started by the caller" | tee -a "$status"
else
  if command -v nvidia-cuda-mps-control > /dev/null && nvidia-cuda-mps-control -d 2> /dev/null; then mps=1; fi
  echo "MPS: $mps" | tee -a "$status"
fi
# a variant: model:beta[:opt], opt either an order (`dgcs train --order`, commas) or spS
# (`--sampled-parents-from S`); factored only
kind_of() { echo "${1%%:*}"; }
beta_of() { local r=${1#*:}; echo "${r%%:*}"; }
opt_of() { local r=${1#*:}; [ "$r" != "${r#*:}" ] && echo "${r#*:}"; }
opt_args() { local o; o=$(opt_of "$1"); case $o in "") ;; sp*) echo "--sampled-parents-from ${o#sp}" ;; *) echo "--order $o" ;; esac; }
name_of() { local o; o=$(opt_of "$1"); o=${o//,/_}; [ -n "$o" ] && [ "${o#sp}" = "$o" ] && o=o$o; echo "$(kind_of "$1")-b$(beta_of "$1")${o:+-$o}-s$2"; }
# whatever happens: MPS stopped (if this script started it) and the logs archived
finish() {
  [ "$mps" = 1 ] && echo quit | nvidia-cuda-mps-control
  (cd "$state" && tar -czf "$out/table1_logs.tgz" logs)
}
trap finish EXIT

if [[ " $stages " == *" train "* ]]; then
  start=$(date +%s)
  # leave the later stages their caps
  reserve=10
  [[ " $stages " == *" eval "* ]] && reserve=$(( reserve + eval_s + 10 ))
  [[ " $stages " == *" trials "* ]] && reserve=$(( reserve + 3 * trials_s + 10 ))
  train_s=$(cap "$train_s" "$reserve")
  echo "training cap: $train_s s" | tee -a "$status"
  for s in $seeds; do
    for v in $variants; do
      n=$(name_of "$v" "$s")
      read -r -a o <<< "$(opt_args "$v")"
      timeout -k 10 "$train_s" "$dgcs" train --data "$data" --out "$state/models/$n.safetensors" --model "$(kind_of "$v")" \
        --beta "$(beta_of "$v")" "${o[@]}" --steps "$steps" --seed "$s" --device "$device" --threads 1 --save-every 250 \
        --eval-every 1000 --eval-scenes 8 --eval-seeds 16 --log "$state/logs/$n.csv" "${train_args[@]}" >> "$state/logs/$n.log" 2>&1 &
    done
  done
  wait
  echo "training: $(( $(date +%s) - start )) s" | tee -a "$status"
fi
for s in $seeds; do
  for v in $variants; do
    n=$(name_of "$v" "$s")
    echo "$n: $("$dgcs" model info "$state/models/$n.safetensors" 2>&1 | head -1 | sed 's/.*: task/task/')" | tee -a "$status"
  done
done

if [[ " $stages " == *" eval "* ]] && [ "$(left)" -lt 60 ]; then
  echo "eval: skipped, $(left) s left" | tee -a "$status"
  failed=1
elif [[ " $stages " == *" eval "* ]]; then
  start=$(date +%s)
  reserve=10
  [[ " $stages " == *" trials "* ]] && reserve=$(( reserve + 3 * trials_s + 10 ))
  eval_s=$(cap "$eval_s" "$reserve")
  for s in $seeds; do
    for v in $variants; do
      n=$(name_of "$v" "$s")
      rm -f "$state/eval/$n.json"  # never a stale result
      "$dgcs" model strip --in "$state/models/$n.safetensors" --out "$state/eval/$n.gen.safetensors" > /dev/null 2>&1 ||
        { echo "$n: no model to evaluate" | tee -a "$status"; failed=1; continue; }
      # the seeds on the GPU; should that fail, on the CPU (the same model, the CPU's kernels)
      ev() { timeout -k 10 "$eval_s" "$dgcs" evaluate --model "$state/eval/$n.gen.safetensors" --data "$data" --json --test-instances "$eval_instances" \
               --n "$eval_n" --projector batched --workers "$eval_workers" --device "$1"; }
      # the JSON only when evaluate succeeded (a temp file renamed)
      { ev "$device" > "$state/eval/$n.json.tmp" 2> "$state/eval/$n.err"; rc=$?
        if [ $rc -ne 0 ] && [ $rc -ne 124 ] && [ "$(left "$reserve")" -gt 60 ]; then  # failed, not cut at EVAL_S
          echo "rc $rc; retrying on the CPU" >> "$state/eval/$n.err"
          ev cpu > "$state/eval/$n.json.tmp" 2>> "$state/eval/$n.err"; rc=$?
        fi
        if [ $rc -eq 0 ]; then mv "$state/eval/$n.json.tmp" "$state/eval/$n.json"; else echo "rc $rc" >> "$state/eval/$n.err"; fi; } &
    done
  done
  for b in ${BASELINES-rand rand-data}; do
    rm -f "$state/eval/$b.json"
    { timeout -k 10 "$eval_s" "$dgcs" evaluate --seeder "$b" --data "$data" --json --test-instances "$eval_instances" --n "$eval_n" \
        --projector batched --workers "$eval_workers" > "$state/eval/$b.json.tmp" 2> "$state/eval/$b.err" &&
        mv "$state/eval/$b.json.tmp" "$state/eval/$b.json"; } &
  done
  wait
  for f in "$state"/eval/*.json.tmp; do [ -e "$f" ] && { echo "$(basename "$f" .json.tmp): no result ($(tail -1 "${f%.json.tmp}.err"))" | tee -a "$status"; failed=1; rm -f "$f"; }; done
  echo "evaluation: $(( $(date +%s) - start )) s (n $eval_n, $eval_instances instances, batched projector)" | tee -a "$status"
  for f in "$state"/eval/*.json; do
    [ -e "$f" ] || continue
    python3 -c "import json,sys; m=json.load(open(sys.argv[1]))['mean']; print(sys.argv[1].split('/')[-1], ' '.join(f'{k} {m[k]:.3f}' if isinstance(m[k], float) else f'{k} {m[k]}' for k in ('error','seed_precision','seed_coverage','success_rate','solution_precision','solution_coverage','mode_coverage')))" "$f" 2>&1 | tee -a "$status"
  done
  (cd "$state/eval" && tar -czf "$out/table1_eval.tgz" ./*.json ./*.err 2> /dev/null)
  # the joint models, stripped, one file per beta (each file that comes back must stay under 16 MiB)
  for b in $(for v in $variants; do [ "$(kind_of "$v")" = joint ] && beta_of "$v"; done); do
    (cd "$state/eval" && tar -czf "$out/table1_models_joint_b$b.tgz" joint-b$b-*.gen.safetensors 2> /dev/null)
  done
fi
if [[ " $stages " == *" trials "* ]] && [ "$(left)" -lt 60 ]; then
  echo "trials: skipped, $(left) s left" | tee -a "$status"
  failed=1
elif [[ " $stages " == *" trials "* ]]; then
  tdata=$(cd "${TRIALS_DATA:?the trials stage needs TRIALS_DATA}" && pwd) || exit 2
  tm=$state/eval/${TRIALS_MODEL:-joint-b10-s0}.gen.safetensors
  trials=$D/build/bench/bench_trials
  mkdir -p "$state/trials"
  for s in deep deep-mix rand-data; do
    case $s in
      deep) extra=(--seeder deep --model "$tm" --device "$device") ;;
      deep-mix) extra=(--seeder deep --model "$tm" --device "$device" --rand-share 0.5) ;;
      *) extra=(--seeder "$s") ;;
    esac
    start=$(date +%s)
    timeout -k 10 "$(cap "$trials_s" 5)" "$trials" --data "$tdata" --pool "$data" "${extra[@]}" --trials 10 --repeats "${TRIALS_REPEATS:-5}" \
      --workers "$(nproc)" --json "$state/trials/trials_$s.json" > "$state/trials/trials_$s.log" 2>&1
    rc=$?
    [ $rc -eq 0 ] || failed=1
    echo "trials $s: rc $rc in $(( $(date +%s) - start )) s: $(python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(f\"mean trials {r['mean_trials']:.2f} +- {r['mean_trials_std_over_instances']:.2f}, solved within 10 {r['solved_within_trials_mean']:.3f}, per-seed {r['per_seed_success_rate']:.3f}\")" "$state/trials/trials_$s.json" 2>&1 | tail -1)" | tee -a "$status"
  done
  (cd "$state" && tar -czf "$out/table1_trials.tgz" trials)
fi
ls -la "$out"
[ "$failed" = 0 ] || echo "gpu_table1.sh: some results are missing (see $status)" >&2
exit "$failed"
