#include "seed_ranking.h"

#include "dgcs/error.h"
#include "dgcs/io/npy.h"
#include "dgcs/projection/seeders.h"

namespace dgcs::cli {

SeedRanking parse_seed_ranking(const Args& args, long long n) {
  SeedRanking r;
  if (auto f = args.get("rank-from")) {
    r.from_given = true;
    r.from = parse_int(*f, "--rank-from");
    if (r.from != 0 && (r.from < n || r.from > 10000000))
      throw UsageError{"--rank-from N: the candidates to rank, at least --n (" + std::to_string(n) + ") and at most 1e7 (0: off), got " +
                       std::to_string(r.from)};
  }
  if (auto d = args.get("min-distance")) {
    r.distance_given = true;
    r.min_distance = parse_double(*d, "--min-distance");
    if (!(r.min_distance >= 0)) throw UsageError{"--min-distance must be >= 0"};
  }
  return r;
}

void check_seed_ranking(const SeedRanking& r) {
  if (r.distance_given && r.from == 0) throw UsageError{"--min-distance goes with --rank-from (nothing is ranked)"};
}

void check_pool_task(const std::string& pool, const std::string& task) {
  if (pool.size() < 4 || pool.compare(pool.size() - 4, 4, ".npz") != 0) return;
  const NpzFile z = read_npz(pool);
  if (!z.find("task")) return;
  const std::string pool_task = decode_npy(*z.find("task")).bytes;
  if (pool_task != task)
    throw Error(pool + ": a Rand Data pool of task \"" + pool_task + "\", not the scene's \"" + task + "\"");
}

std::vector<std::vector<double>> ranked_seeds(const SeedRanking& r, const Problem& problem, std::vector<std::vector<double>> drawn,
                                              long long n) {
  if (r.from == 0) return drawn;
  return rank_seeds(problem, drawn, int(n), r.min_distance);
}

}  // namespace dgcs::cli
