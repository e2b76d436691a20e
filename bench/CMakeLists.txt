# Google Benchmark programs (filled in by the benchmarks).
