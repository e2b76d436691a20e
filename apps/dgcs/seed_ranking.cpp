#include "seed_ranking.h"

#include "dgcs/projection/seeders.h"

namespace dgcs::cli {

SeedRanking parse_seed_ranking(const Args& args, long long n) {
  SeedRanking r;
  if (auto f = args.get("rank-from")) {
    r.from = parse_int(*f, "--rank-from");
    if (r.from < n || r.from > 10000000)
      throw UsageError{"--rank-from N: the candidates to rank, at least --n (" + std::to_string(n) + ") and at most 1e7, got " +
                       std::to_string(r.from)};
  }
  if (auto d = args.get("min-distance")) {
    if (r.from == 0) throw UsageError{"--min-distance goes with --rank-from"};
    r.min_distance = parse_double(*d, "--min-distance");
    if (!(r.min_distance >= 0)) throw UsageError{"--min-distance must be >= 0"};
  }
  return r;
}

std::vector<std::vector<double>> ranked_seeds(const SeedRanking& r, const Problem& problem, std::vector<std::vector<double>> drawn,
                                              long long n) {
  if (r.from == 0) return drawn;
  return rank_seeds(problem, drawn, int(n), r.min_distance);
}

}  // namespace dgcs::cli
