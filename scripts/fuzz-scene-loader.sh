#!/usr/bin/env bash
# Builds the scene loader's libFuzzer target (clang, ASan + UBSan) in build-fuzz/ and runs it.
#   scripts/fuzz-scene-loader.sh [SECONDS] [libFuzzer options...]     (default: 60 seconds)
# e.g. scripts/fuzz-scene-loader.sh 600 -jobs=2 -workers=2
# New inputs go to build-fuzz/fuzz-corpus/scene (the seed corpus fuzz/corpus/scene is only read);
# a crashing input is written to build-fuzz/fuzz-artifacts/. See docs/fuzzing.md.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
seconds=${1:-60}
[[ $# -gt 0 ]] && shift
if ! [[ $seconds =~ ^[0-9]+$ ]] || [[ $seconds -eq 0 ]]; then
  echo "usage: $0 [SECONDS] [libFuzzer options...]  (SECONDS: a positive integer, default 60)" >&2
  exit 2
fi
build=${DGCS_FUZZ_BUILD_DIR:-$root/build-fuzz}
cxx=${DGCS_FUZZ_CXX:-clang++}
command -v "$cxx" >/dev/null || { echo "$0: $cxx not found (install clang, or set DGCS_FUZZ_CXX)" >&2; exit 1; }

cmake -S "$root" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DDGCS_BUILD_FUZZ=ON -DDGCS_BUILD_TESTS=OFF -DDGCS_BUILD_BENCH=OFF -DDGCS_CUDA=OFF >/dev/null
ninja -C "$build" fuzz_scene_loader

corpus=$build/fuzz-corpus/scene
artifacts=$build/fuzz-artifacts
mkdir -p "$corpus" "$artifacts"
exec "$build/fuzz/fuzz_scene_loader" -max_total_time="$seconds" -dict="$root/fuzz/scene.dict" \
  -artifact_prefix="$artifacts/" -print_final_stats=1 "$@" "$corpus" "$root/fuzz/corpus/scene"
