// Rand and Rand Data seeders (seeders.h).
#include "dgcs/projection/seeders.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dgcs/error.h"
#include "dgcs/math/philox.h"

namespace dgcs {

std::vector<std::vector<double>> rand_seeds(const Problem& problem, const std::vector<double>& ref, std::uint64_t seed,
                                            int n, const RandSeederOptions& o) {
  DGCS_CHECK(n >= 0, "rand_seeds: n must be >= 0");
  DGCS_CHECK(o.position_spread >= 0 && o.quat_spread >= 0 && o.joint_spread >= 0 && o.base_position_spread >= 0 &&
                 o.base_yaw_spread >= 0,
             "rand_seeds: spreads must be >= 0");
  const int dim = problem.num_variables();
  if (int(ref.size()) != dim)
    throw Error("rand_seeds: the reference has " + std::to_string(ref.size()) + " values, the problem " +
                std::to_string(dim) + " variables");
  // the spread of every component, from its variable's kind
  std::vector<double> spread(size_t(dim), 0.0);
  std::vector<int> quats;
  for (const VariableInfo& v : problem.variables()) {
    for (int c = 0; c < v.size; ++c) {
      double s;
      if (v.kind == "pose_wxyz") {
        s = c < 3 ? o.position_spread : o.quat_spread;
      } else if (v.kind == "joints") {
        s = o.joint_spread;
      } else if (v.kind == "base_se2") {
        s = c < 2 ? o.base_position_spread : o.base_yaw_spread;
      } else {
        throw Error("rand_seeds: variable '" + v.name + "' has kind '" + v.kind + "', which has no spread");
      }
      spread[size_t(v.offset + c)] = s;
    }
    if (v.kind == "pose_wxyz") quats.push_back(v.offset + 3);
  }
  const auto& lo = problem.lower();
  const auto& hi = problem.upper();
  std::vector<std::vector<double>> out(size_t(n), ref);
  for (int i = 0; i < n; ++i) {
    PhiloxStream rng(seed, std::uint64_t(i));
    std::vector<double>& x = out[size_t(i)];
    for (int k = 0; k < dim; ++k) x[size_t(k)] += spread[size_t(k)] * rng.normal();
    for (int off : quats) {  // normalize the quaternions (keep the reference's if degenerate)
      double s = 0;
      for (int c = 0; c < 4; ++c) s += x[size_t(off + c)] * x[size_t(off + c)];
      s = std::sqrt(s);
      for (int c = 0; c < 4; ++c) x[size_t(off + c)] = s > 1e-9 ? x[size_t(off + c)] / s : ref[size_t(off + c)];
    }
    for (int k = 0; k < dim; ++k) x[size_t(k)] = std::min(hi[size_t(k)], std::max(lo[size_t(k)], x[size_t(k)]));
  }
  return out;
}

std::vector<std::vector<double>> rand_data_seeds(const std::vector<std::vector<double>>& solutions, int dim,
                                                 std::uint64_t seed, int n) {
  if (solutions.empty()) throw Error("rand-data: the set of solutions is empty");
  DGCS_CHECK(n >= 0, "rand_data_seeds: n must be >= 0");
  for (size_t r = 0; r < solutions.size(); ++r)
    if (int(solutions[r].size()) != dim)
      throw Error("rand-data: solution " + std::to_string(r) + " has " + std::to_string(solutions[r].size()) +
                  " values, the problem has " + std::to_string(dim) + " variables");
  std::vector<std::vector<double>> out;
  out.reserve(size_t(n));
  for (int i = 0; i < n; ++i) {
    PhiloxStream rng(seed, std::uint64_t(i));
    out.push_back(solutions[rng.below(std::uint32_t(solutions.size()))]);
  }
  return out;
}

bool is_rand_in_mix(int i, double share) {
  return std::floor(double(i + 1) * share) > std::floor(double(i) * share);
}

void mix_in_rand_seeds(const Problem& problem, const std::vector<double>& reference, std::uint64_t seed, double share,
                       std::vector<std::vector<double>>& seeds, const RandSeederOptions& options) {
  if (!(share >= 0 && share <= 1)) throw Error("the Rand share of a seed mix must be in [0, 1], it is " + std::to_string(share));
  if (share == 0 || seeds.empty()) return;
  mix_in_seeds(rand_seeds(problem, reference, seed, int(seeds.size()), options), share, seeds);
}

void mix_in_seeds(const std::vector<std::vector<double>>& others, double share, std::vector<std::vector<double>>& seeds) {
  if (!(share >= 0 && share <= 1)) throw Error("the share of a seed mix must be in [0, 1], it is " + std::to_string(share));
  if (share == 0) return;
  if (others.size() < seeds.size()) throw Error("mix_in_seeds: " + std::to_string(others.size()) + " seeds to mix into " + std::to_string(seeds.size()));
  for (size_t i = 0; i < seeds.size(); ++i)
    if (is_rand_in_mix(int(i), share)) seeds[i] = others[i];
}

std::vector<std::vector<double>> thin_rows(const std::vector<std::vector<double>>& rows, std::size_t k) {
  if (rows.size() <= k) return rows;
  std::vector<std::vector<double>> out;
  for (std::size_t i = 0; i < k; ++i) out.push_back(rows[std::size_t((unsigned long long)i * rows.size() / k)]);
  return out;
}

double seed_violation_sq(const Problem& problem, const std::vector<double>& seed) {
  if (int(seed.size()) != problem.num_variables())
    throw Error("seed_violation_sq: a seed of " + std::to_string(seed.size()) + " values for a problem of " +
                std::to_string(problem.num_variables()));
  const double inf = std::numeric_limits<double>::infinity();
  for (double v : seed)
    if (!std::isfinite(v)) return inf;
  const std::vector<double> x = wrap_seed_yaws(problem, seed);
  std::vector<double> f(std::size_t(problem.num_constraints()));
  problem.evaluate(x.data(), f.data(), nullptr);
  for (double v : f)
    if (!std::isfinite(v)) return inf;
  double s = 0;
  for (const BlockInfo& b : problem.blocks())
    for (int r = b.row; r < b.row + b.rows; ++r) {
      const double v = b.type == ConstraintType::kEquality ? f[std::size_t(r)] : std::max(0.0, f[std::size_t(r)]);
      s += (b.scale * v) * (b.scale * v);
    }
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double out = std::max({0.0, problem.lower()[k] - x[k], x[k] - problem.upper()[k]});
    s += out * out;
  }
  return std::isfinite(s) ? s : std::numeric_limits<double>::infinity();
}

std::vector<std::vector<double>> rank_seeds(const Problem& problem, const std::vector<std::vector<double>>& candidates, int n,
                                            double min_distance) {
  if (n < 0) throw Error("rank_seeds: n must be >= 0, got " + std::to_string(n));
  if (!(min_distance >= 0)) throw Error("rank_seeds: min_distance must be >= 0");
  const std::size_t dim = std::size_t(problem.num_variables());
  std::vector<double> score;
  for (const auto& c : candidates) score.push_back(seed_violation_sq(problem, c));  // checks the size
  std::vector<std::size_t> order(candidates.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return score[a] < score[b]; });
  auto distance = [&](const std::vector<double>& a, const std::vector<double>& b) {
    double s = 0;
    for (std::size_t k = 0; k < dim; ++k) {
      const double range = problem.upper()[k] - problem.lower()[k];
      if (!(range > 0) || !std::isfinite(range)) continue;  // a fixed or unbounded component: no scale
      const double d = (a[k] - b[k]) / range;
      s += d * d;
    }
    return std::sqrt(s / double(dim));
  };
  const std::size_t want = std::min(std::size_t(n), candidates.size());
  std::vector<std::vector<double>> out;
  std::vector<std::size_t> skipped;
  for (std::size_t i : order) {
    if (out.size() == want) break;
    bool near = false;  // (min_distance 0: nothing is near; the comparisons are skipped)
    for (std::size_t k = 0; k < out.size() && min_distance > 0 && !near; ++k) near = distance(candidates[i], out[k]) < min_distance;
    if (near)
      skipped.push_back(i);
    else
      out.push_back(candidates[i]);
  }
  for (std::size_t k = 0; k < skipped.size() && out.size() < want; ++k) out.push_back(candidates[skipped[k]]);
  return out;
}

}  // namespace dgcs
