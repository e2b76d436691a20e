#!/usr/bin/env bash
# One GPU-machine call (2026-12-25, issue 14): ranked seeds (--rank-from) on the host's 16 cores.
#   1. the time to an instance's first feasible sample (bench_trials --first-feasible 16) for the
#      shipped model mixed with Rand Data and ranked, with the Ipopt pool and the hybrid, and for
#      Rand Data ranked, per task;
#   2. Fig. 6 trials, REPEATS repeats (10), on the 200 fresh Assembly and Handover instances: Rand
#      Data against the model mixed with Rand Data and ranked.
# Prepare here (.devcarry/ is ignored through .git/info/exclude): .devcarry/bundle.tgz (see
# bench/gpu_ship_models_call.sh), .devcarry/t1data.tgz (the Table 1 pick-place dataset: data/),
# .devcarry/asm200.tgz (asm200/: 200 fresh assembly instances), .devcarry/asmpool.tgz
# (assembly-data/: the 4000-instance assembly training set, its train split the Rand Data pool),
# .devcarry/ho200.tgz (data/ of the 200-instance handover dataset: its train split the pool, its
# test split the 200 fresh instances); then run(command="bash bench/gpu_ranked_call.sh",
# carry=[".devcarry"], timeout_s=600). Environment: REPEATS (10), RANK_FROM (100), FF_INSTANCES (30),
# TRIAL_CAP_S (105), WALL_S (575).
set -u
tar xzf .devcarry/bundle.tgz
D=$PWD/.devbuild-gpu
W=$PWD/gpu-out/ranked; mkdir -p "$W/pp" "$W/ho"
tar xzf .devcarry/t1data.tgz -C "$W/pp"; tar xzf .devcarry/asm200.tgz -C "$W"; tar xzf .devcarry/asmpool.tgz -C "$W"
tar xzf .devcarry/ho200.tgz -C "$W/ho"
export LD_LIBRARY_PATH=$D/devlibs:/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
T=$D/build/bench/bench_trials
n=$(nproc); R=${RANK_FROM:-100}
echo "$n CPUs; $(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader)" | tee "$OUT/host.txt"
left() { echo $(( ${WALL_S:-575} - SECONDS )); }
data_of() { case $1 in pick-place) echo "--data $W/pp/data";; assembly) echo "--data $W/asm200 --pool $W/assembly-data";; handover) echo "--data $W/ho/data";; esac; }
summary() { python3 -c "
import json,sys
r=json.load(open(sys.argv[1]))
print(f\"mean trials {r['mean_trials']:.3f} (sd over repeats {r['mean_trials_std_over_repeats']:.3f}), solved {r['solved_within_trials_mean']:.3f}, per seed {r['per_seed_success_rate']:.3f}, wall {r['wall_s']:.1f} s, first feasible median {r['first_feasible_ms_median']:.1f} p95 {r['first_feasible_ms_p95']:.1f} ms ({r['first_feasible_unsolved']} unsolved)\")" "$1" 2>&1 | tail -1; }
for t in pick-place assembly handover; do
  read -r -a d <<< "$(data_of $t)"
  for run in deep-rd:ipopt deep-rd:hybrid rand-data:ipopt; do
    s=${run%%:*} proj=${run##*:}
    [ "$(left)" -gt 40 ] || { echo "first feasible: no time left for $t $run" | tee -a "$OUT/first.txt"; continue; }
    case $s in deep-rd) e=(--seeder deep --model "$PWD/models/$t.safetensors" --device ${DEVICE:-cuda} --rand-data-share 0.5);; *) e=(--seeder rand-data);; esac
    name=first_${t}_${s}_rank${R}_$proj
    timeout $(( $(left) - 30 < 60 ? $(left) - 30 : 60 )) $T "${d[@]}" "${e[@]}" --rank-from $R --trials 1 --repeats 1 --workers $n \
      --test-problems ${FF_INSTANCES:-30} --first-feasible 16 --first-feasible-projector $proj --json "$W/$name.json" > "$W/$name.log" 2>&1
    echo "$t $s rank $R $proj: rc $? $(summary "$W/$name.json")" | tee -a "$OUT/first.txt"
  done
done
for t in assembly handover; do
  read -r -a d <<< "$(data_of $t)"
  for s in deep-rd rand-data; do
    [ "$(left)" -gt 40 ] || { echo "trials: no time left for $t $s" | tee -a "$OUT/trials.txt"; continue; }
    case $s in deep-rd) e=(--seeder deep --model "$PWD/models/$t.safetensors" --device ${DEVICE:-cuda} --rand-data-share 0.5 --rank-from $R);; *) e=(--seeder rand-data);; esac
    name=trials_${t}_$s
    cap=$(( $(left) - 20 < ${TRIAL_CAP_S:-105} ? $(left) - 20 : ${TRIAL_CAP_S:-105} ))
    timeout $cap $T "${d[@]}" "${e[@]}" --trials 10 --repeats ${REPEATS:-10} --workers $n --json "$W/$name.json" > "$W/$name.log" 2>&1
    echo "$t $s trials x ${REPEATS:-10} repeats: rc $? $(summary "$W/$name.json")" | tee -a "$OUT/trials.txt"
  done
done
(cd "$W" && tar -czf "$OUT/ranked.tgz" ./*.json ./*.log)
ls -la "$OUT"
echo "total $SECONDS s"
