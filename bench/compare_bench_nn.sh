#!/usr/bin/env bash
# Two bench_nn binaries back to back in one run (docs/nn.md, "Threads and speed"): the before and
# after of a change to the CPU network ops, on the same machine at the same time, alternating per
# batch so that the load of a shared machine falls on both alike.
# Usage: bench/compare_bench_nn.sh BEFORE_BENCH_NN AFTER_BENCH_NN OUT_DIR [batches, default "64 256"]
# Environment: REPS (default 3), MAX_THREADS (default 2), FILTER (default NnTrainStep|NnGeneratorForward).
# Writes OUT_DIR/{before,after}_b<B>.json (google-benchmark JSON; medians in the aggregates).
set -euo pipefail
before=$1 after=$2 out=$3 batches=${4:-"64 256"}
mkdir -p "$out"
for b in $batches; do
  for which in before after; do
    bin=$before; [ "$which" = after ] && bin=$after
    echo "== $which, batch $b" >&2
    DGCS_BENCH_BATCH=$b DGCS_BENCH_MAX_THREADS=${MAX_THREADS:-2} "$bin" \
      --benchmark_filter="${FILTER:-NnTrainStep|NnGeneratorForward}" --benchmark_repetitions="${REPS:-3}" \
      --benchmark_out="$out/${which}_b$b.json" --benchmark_out_format=json >&2
  done
done
