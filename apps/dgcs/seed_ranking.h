// `--rank-from N [--min-distance D]` of `dgcs solve` and `dgcs sample`: N candidate seeds drawn,
// the n to project chosen and ordered by rank_seeds (dgcs/projection/seeders.h: by the analytic
// term's squared violation, near-duplicates of a chosen seed pushed back). Measured on 200 fresh
// instances per task: docs/projection-speed.md, "Ranked seeds".
#pragma once

#include <string>
#include <vector>

#include "cli.h"
#include "dgcs/problem/problem.h"

namespace dgcs::cli {

struct SeedRanking {
  long long from = 0;         // 0: off (the n seeds as drawn)
  double min_distance = 0.05; // RMS over components, in units of each component's bound range
  bool from_given = false, distance_given = false;
  long long draws(long long n) const { return from > 0 ? from : n; }
};

// Reads --rank-from (0: off; else n .. 1e7) and --min-distance (>= 0); UsageError otherwise.
SeedRanking parse_seed_ranking(const Args& args, long long n);
// Once a command has set its defaults: UsageError for --min-distance while nothing is ranked.
void check_seed_ranking(const SeedRanking& r);

// A Rand Data pool of `dgcs dataset pool` records its task ("task" entry): dgcs::Error naming
// both when it is not `task`. Other pools (solve/sample .npz, JSON) are not checked.
void check_pool_task(const std::string& pool, const std::string& task);

// The n seeds to project: `drawn` itself when ranking is off, else rank_seeds(problem, drawn, n, D).
std::vector<std::vector<double>> ranked_seeds(const SeedRanking& r, const Problem& problem,
                                              std::vector<std::vector<double>> drawn, long long n);

}  // namespace dgcs::cli
