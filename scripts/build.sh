#!/usr/bin/env bash
# Configures and builds dgcs into build/ (Ninja, Release; the CUDA backend where nvcc is found,
# for the H100: architecture 90). An existing build/ is reused: only what changed is rebuilt.
# Usage: scripts/build.sh [-DVAR=VALUE ...] [--target NAME ...]
#   -D...     extra CMake settings (e.g. -DDGCS_CUDA=OFF)
#   --target  build only these targets (default: everything)
# Environment: DGCS_BUILD_DIR (default build), DGCS_JOBS (default: the number of cores).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

build_dir=${DGCS_BUILD_DIR:-build}
jobs=${DGCS_JOBS:-$(nproc)}
defs=()
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    -D*) defs+=("$1") ;;
    --target) targets+=(--target "${2:?--target needs a name}"); shift ;;
    *) echo "build.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done

generator=(-G Ninja)
[ -f "$build_dir/CMakeCache.txt" ] && generator=()  # keep the generator a reused build dir has
echo "build.sh: configuring $build_dir"
cmake -S . -B "$build_dir" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CUDA_ARCHITECTURES=90 "${defs[@]}"
echo "build.sh: building $build_dir (${targets[*]:-all targets}, $jobs jobs)"
cmake --build "$build_dir" -j "$jobs" "${targets[@]}"
