#!/usr/bin/env bash
# THE main job (README): installs what is missing, builds the `dgcs` program, and runs the
# pipeline as far as it exists, on its built-in default (Pick-and-Place, seed 1; then Handover and
# Assembly, seed 1), into out/demo/.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/install-deps.sh
bash scripts/build.sh --target dgcs
dgcs=${DGCS_BUILD_DIR:-build}/apps/dgcs
out=out/demo
mkdir -p "$out"

n=0
step() {  # step "what it does" command...: prints the step and its command, then runs it
  n=$((n + 1))
  echo
  echo "== demo step $n: $1"
  shift
  echo "\$ $*"
  "$@"
}

step "a random Pick-and-Place scene (seed 1)" \
  "$dgcs" scene new --task pick-place --seed 1 --out "$out/scene.json"
step "its picture (a top view and the four channels of the image tau) and tau itself (.npy)" \
  "$dgcs" render "$out/scene.json" --out "$out/scene.png" --tau-out "$out/tau.npy"
step "forward kinematics of the Panda's ready pose q = (0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4)" \
  "$dgcs" fk --q 0,-0.785398,0,-2.356194,0,1.570796,0.785398

step "project 32 Rand seeds onto the constraint manifold with Ipopt, in parallel worker processes" \
  "$dgcs" solve "$out/scene.json" --seeder rand --n 32 --seed 1 --out "$out/solutions.npz" --report "$out/report.json"
step "a picture of a few solutions: the arm's spheres at pick (faint) and place (strong)" \
  "$dgcs" render "$out/scene.json" --solutions "$out/solutions.npz" --max-solutions 3 --out "$out/solutions.png"
step "the constraint check of the first feasible solution: each constraint's violation (feasible: exit 0)" \
  "$dgcs" check "$out/scene.json" "$out/solutions.npz" --row 0
step "32 seeds of the shipped Pick-and-Place generator (models/pick-place.safetensors), every second one Rand's (--rand-share 0.5, this task's default), projected the same way" \
  "$dgcs" sample --scene "$out/scene.json" --n 32 --seed 1 --project --out "$out/model-solutions.npz"
step "a picture of a few of the generator's solutions" \
  "$dgcs" render "$out/scene.json" --solutions "$out/model-solutions.npz" --max-solutions 3 --out "$out/model-solutions.png"

# The two-robot tasks, the same pipeline: two mobile Pandas (their bases are variables too).
# Scene seeds: handover 1, assembly 2 (assembly's seed 1 under the re-tuned hard preset is an
# instance none of these 16 Rand seeds solves: a hard preset has such instances, Fig. 6).
for task in handover assembly; do
  seed=1
  [ "$task" = assembly ] && seed=2
  step "a random $task scene (seed $seed): two mobile Pandas, 3-5 obstacles" \
    "$dgcs" scene new --task "$task" --seed "$seed" --out "$out/$task.json"
  step "project 16 Rand seeds of the $task problem (62 variables)" \
    "$dgcs" solve "$out/$task.json" --seeder rand --n 16 --seed 1 --out "$out/$task-solutions.npz" --report "$out/$task-report.json"
  if grep -Eq '"n_feasible":[[:space:]]*0[^0-9.]' "$out/$task-report.json"; then
    echo "(no feasible solution among the 16: no picture of $task solutions)"
  else
    step "a picture of its solutions: both arms at every keyframe" \
      "$dgcs" render "$out/$task.json" --solutions "$out/$task-solutions.npz" --max-solutions 2 --out "$out/$task-solutions.png"
  fi
  if [ -f "models/$task.safetensors" ]; then
    step "16 seeds of the shipped $task generator (models/$task.safetensors; the default: its seeds mixed 1:1 with the shipped Rand Data pool's, the 16 least violating of 100 drawn), projected the same way" \
      "$dgcs" sample --scene "$out/$task.json" --n 16 --seed 1 --project --out "$out/$task-model-solutions.npz"
  fi
done

# A sanity check of the constraint model on a hand-made scene whose exact solution is known.
step "a hand-made Pick-and-Place scene and an exact solution of it" \
  "$dgcs" example --out-scene "$out/example_scene.json" --out-x "$out/example_x.json"
step "its constraint check (feasible to rounding: exit 0)" \
  "$dgcs" check "$out/example_scene.json" "$out/example_x.json"

echo
echo "demo: done; outputs in $out/:"
ls -l "$out"
