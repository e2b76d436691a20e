#!/usr/bin/env bash
# The include rules of docs/architecture.md, checked by grep (ctest: check_includes).
#   core (core/, with core/projection/)  includes core headers only: never dgcs/cpu, dgcs/cuda
#                                        (kernels), dgcs/scenes, dgcs/dataset or an apps header;
#                                        dgcs_core itself never dgcs/projection (a library above it),
#                                        the projection's headers no task's problem header
#   cpu                                  core and cpu only (never kernels, scenes, dataset, apps)
#   kernels                              core and kernels only (never cpu, scenes, dataset, apps)
#   scenes (scenes/, with scenes/dataset/) core and scenes (never cpu, kernels, apps); dgcs_scenes
#                                        itself never dgcs/dataset (a library above it)
#   apps, tests, bench, fuzz             anything
# Usage: tests/check_includes.sh [REPO_ROOT]   (exit 0: no violation; 1: violations, listed)
#        tests/check_includes.sh --self-test   (a small tree with one violation of each rule
#                                               must be caught)
set -euo pipefail

check_tree() {
  local root=$1 violations=0
  cd "$root"
  local apps_headers=()
  if [ -d apps/dgcs ]; then
    while IFS= read -r h; do apps_headers+=("${h##*/}"); done < <(find apps -name '*.h' -o -name '*.hpp' | sort)
  fi
  local files
  files=$(find core cpu kernels scenes -type f \( -name '*.h' -o -name '*.hpp' -o -name '*.cpp' -o -name '*.cu' -o -name '*.cuh' \) 2>/dev/null | sort)
  local f
  for f in $files; do
    local layer forbidden=() why
    case "$f" in
      core/projection/include/*) layer="core (projection headers)"
        forbidden=(dgcs/cpu/ dgcs/cuda/ dgcs/scenes/ dgcs/dataset/ dgcs/problem/pick_place_ dgcs/problem/handover_ dgcs/problem/assembly_) ;;
      core/projection/*) layer="core (projection)"; forbidden=(dgcs/cpu/ dgcs/cuda/ dgcs/scenes/ dgcs/dataset/) ;;
      core/*) layer="core"; forbidden=(dgcs/cpu/ dgcs/cuda/ dgcs/scenes/ dgcs/dataset/ dgcs/projection/) ;;
      cpu/*) layer="cpu"; forbidden=(dgcs/cuda/ dgcs/scenes/ dgcs/dataset/) ;;
      kernels/*) layer="kernels"; forbidden=(dgcs/cpu/ dgcs/scenes/ dgcs/dataset/) ;;
      scenes/dataset/*) layer="scenes (dataset)"; forbidden=(dgcs/cpu/ dgcs/cuda/) ;;
      scenes/*) layer="scenes"; forbidden=(dgcs/cpu/ dgcs/cuda/ dgcs/dataset/) ;;
      *) continue ;;
    esac
    local n line entry re='^[[:space:]]*#[[:space:]]*include[[:space:]]*["<]([^">]+)[">]'
    while IFS= read -r entry; do
      n=${entry%%:*}
      line=${entry#*:}
      [[ "$line" =~ $re ]] || continue
      local inc=${BASH_REMATCH[1]} bad=""
      local p
      for p in "${forbidden[@]}"; do
        if [[ "$inc" == "$p"* ]]; then bad="$p"; break; fi
      done
      if [ -z "$bad" ] && [[ "$inc" != dgcs/* ]] && [[ "$inc" != */* || "$inc" == apps/* ]] && [ ! -e "${f%/*}/$inc" ]; then
        local a
        for a in "${apps_headers[@]+"${apps_headers[@]}"}"; do
          if [ "${inc##*/}" = "$a" ]; then bad="an apps header"; break; fi
        done
      fi
      if [ -n "$bad" ]; then
        echo "$f:$n: includes \"$inc\": $layer must not include ${bad%/}"
        violations=$((violations + 1))
      fi
    done < <(grep -n '^[[:space:]]*#[[:space:]]*include' "$f" || true)
  done
  if [ "$violations" -gt 0 ]; then
    echo "check_includes: $violations include(s) against the rules of docs/architecture.md"
    return 1
  fi
  echo "check_includes: $(echo "$files" | wc -l) files of core, cpu, kernels and scenes follow the include rules"
}

self_test() {
  local t
  t=$(mktemp -d)
  trap 'rm -rf "$t"' RETURN
  mkdir -p "$t"/core/src "$t"/core/projection/include/dgcs/projection "$t"/cpu/src "$t"/kernels/src "$t"/scenes/src \
           "$t"/scenes/dataset/src "$t"/apps/dgcs
  echo '#pragma once' > "$t"/apps/dgcs/cli.h
  printf '#include "dgcs/error.h"\n#include "dgcs/scenes/task.h"\n' > "$t"/core/src/a.cpp
  printf '#include "dgcs/projection/pool.h"\n' > "$t"/core/src/b.cpp
  printf '#include "dgcs/problem/handover_problem.h"\n' > "$t"/core/projection/include/dgcs/projection/c.h
  printf '#include <dgcs/cuda/device.h>\n' > "$t"/cpu/src/d.cpp
  printf '#include "dgcs/cpu/nn_ops.h"\n' > "$t"/kernels/src/e.cu
  printf '  #  include "dgcs/cpu/cpu_backend.h"\n' > "$t"/scenes/src/f.cpp
  printf '#include "dgcs/dataset/dataset.h"\n#include "cli.h"\n' > "$t"/scenes/src/g.cpp
  printf '#include "dgcs/scenes/task.h"\n#include "dgcs/projection/pool.h"\n#include "dgcs/dataset/dataset.h"\n' > "$t"/scenes/dataset/src/ok.cpp
  local out rc=0
  out=$(check_tree "$t") || rc=$?
  echo "$out"
  local expect
  for expect in "core/src/a.cpp:2: includes \"dgcs/scenes/task.h\": core must not include dgcs/scenes" \
                "core/src/b.cpp:1: includes \"dgcs/projection/pool.h\": core must not include dgcs/projection" \
                "c.h:1: includes \"dgcs/problem/handover_problem.h\": core (projection headers) must not include dgcs/problem/handover_" \
                "cpu/src/d.cpp:1: includes \"dgcs/cuda/device.h\": cpu must not include dgcs/cuda" \
                "kernels/src/e.cu:1: includes \"dgcs/cpu/nn_ops.h\": kernels must not include dgcs/cpu" \
                "scenes/src/f.cpp:1: includes \"dgcs/cpu/cpu_backend.h\": scenes must not include dgcs/cpu" \
                "scenes/src/g.cpp:1: includes \"dgcs/dataset/dataset.h\": scenes must not include dgcs/dataset" \
                "scenes/src/g.cpp:2: includes \"cli.h\": scenes must not include an apps header" \
                "check_includes: 8 include(s)"; do
    if [[ "$out" != *"$expect"* ]]; then
      echo "check_includes self-test: missed: $expect"
      return 1
    fi
  done
  if [ "$rc" -ne 1 ] || [[ "$out" == *ok.cpp* ]]; then
    echo "check_includes self-test: wrong exit status ($rc) or a false alarm"
    return 1
  fi
  echo "check_includes self-test: ok"
}

if [ "${1:-}" = "--self-test" ]; then
  self_test
else
  check_tree "${1:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"
fi
