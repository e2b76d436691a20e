#include "dgcs/eval/sample_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "dgcs/error.h"

namespace dgcs::eval {

namespace {
constexpr double kPi = 3.14159265358979323846;

void unit(const double* q, double* u) {
  double n = 0;
  for (int i = 0; i < 4; ++i) n += q[i] * q[i];
  n = std::sqrt(n);
  if (!(n > 0) || !std::isfinite(n)) throw Error("rotation_angle: a zero or non-finite quaternion");
  for (int i = 0; i < 4; ++i) u[i] = q[i] / n;
}
}  // namespace

double rotation_angle(const double* qa, const double* qb) {
  double a[4], b[4];
  unit(qa, a);
  unit(qb, b);
  double dot = 0;
  for (int i = 0; i < 4; ++i) dot += a[i] * b[i];
  if (dot < 0)
    for (double& v : b) v = -v;
  double dm = 0, dp = 0;
  for (int i = 0; i < 4; ++i) {
    dm += (a[i] - b[i]) * (a[i] - b[i]);
    dp += (a[i] + b[i]) * (a[i] + b[i]);
  }
  return 4.0 * std::atan2(std::sqrt(dm), std::sqrt(dp));
}

double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}

double solution_distance(const std::vector<VariableInfo>& variables, const double* a, const double* b, const DistanceWeights& w) {
  double s = 0;
  auto sq = [&](int off, int n, double weight) {
    double t = 0;
    for (int i = off; i < off + n; ++i) t += (a[i] - b[i]) * (a[i] - b[i]);
    s += weight * weight * t;
  };
  for (const VariableInfo& v : variables) {
    if (v.kind == "pose_wxyz") {
      if (v.size != 7) throw Error("solution_distance: variable " + v.name + " (pose_wxyz) has " + std::to_string(v.size) + " values, expected 7");
      sq(v.offset, 3, w.position);
      const double th = rotation_angle(a + v.offset + 3, b + v.offset + 3);
      s += w.rotation * w.rotation * th * th;
    } else if (v.kind == "joints") {
      sq(v.offset, v.size, w.joint);
    } else if (v.kind == "base_se2") {
      if (v.size != 3) throw Error("solution_distance: variable " + v.name + " (base_se2) has " + std::to_string(v.size) + " values, expected 3");
      sq(v.offset, 2, w.position);
      const double dy = wrap_angle(a[v.offset + 2] - b[v.offset + 2]);
      s += w.rotation * w.rotation * dy * dy;
    } else {
      sq(v.offset, v.size, w.position);
    }
  }
  return std::sqrt(s);
}

namespace {

// best[i] = min over j (j != i when skip_self) of d(from_i, to_j), the rows cut into contiguous
// chunks over threads; each row's minimum is one thread's serial loop and the caller sums the rows
// in order, so the result is the same for every thread count.
std::vector<double> nearest_distances(const std::vector<VariableInfo>& variables, int dim, const std::vector<double>& from,
                                      const std::vector<double>& to, const DistanceWeights& w, bool skip_self, int max_threads) {
  const std::size_t nf = from.size() / std::size_t(dim), nt = to.size() / std::size_t(dim);
  std::vector<double> best(nf, std::numeric_limits<double>::infinity());
  auto rows = [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i)
      for (std::size_t j = 0; j < nt; ++j)
        if (!skip_self || j != i)
          best[i] = std::min(best[i], solution_distance(variables, &from[i * std::size_t(dim)], &to[j * std::size_t(dim)], w));
  };
  // threads only where the work pays for them (~1e5 distances a thread at least)
  const std::size_t cap = max_threads > 0 ? std::size_t(max_threads) : std::max(1u, std::thread::hardware_concurrency());
  const std::size_t threads = std::min<std::size_t>({cap, 64, std::max<std::size_t>(1, nf * nt / 100000), nf});
  if (threads <= 1) {
    rows(0, nf);
    return best;
  }
  std::vector<std::thread> pool;
  std::exception_ptr failed;
  std::mutex m;
  auto chunk = [&](std::size_t t) {
    try {
      rows(nf * t / threads, nf * (t + 1) / threads);
    } catch (...) {
      std::lock_guard<std::mutex> g(m);
      if (!failed) failed = std::current_exception();
    }
  };
  // chunk 0 on this thread; a thread that cannot be started has its chunk run here too
  std::vector<std::size_t> here = {0};
  for (std::size_t t = 1; t < threads; ++t) {
    try {
      pool.emplace_back(chunk, t);
    } catch (const std::system_error&) {
      here.push_back(t);
    }
  }
  for (std::size_t t : here) chunk(t);
  for (std::thread& th : pool) th.join();
  if (failed) std::rethrow_exception(failed);
  return best;
}

}  // namespace

double mean_nearest_distance(const std::vector<VariableInfo>& variables, int dim, const std::vector<double>& from,
                             const std::vector<double>& to, const DistanceWeights& w, int threads) {
  DGCS_CHECK(dim >= 1 && from.size() % std::size_t(dim) == 0 && to.size() % std::size_t(dim) == 0,
             "mean_nearest_distance: the sets are not rows of dim values");
  const std::size_t nf = from.size() / std::size_t(dim), nt = to.size() / std::size_t(dim);
  if (nf == 0 || nt == 0) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0;
  for (double b : nearest_distances(variables, dim, from, to, w, false, threads)) sum += b;
  return sum / double(nf);
}

double mean_nearest_other(const std::vector<VariableInfo>& variables, int dim, const std::vector<double>& rows, const DistanceWeights& w,
                          int threads) {
  DGCS_CHECK(dim >= 1 && rows.size() % std::size_t(dim) == 0, "mean_nearest_other: the set is not rows of dim values");
  const std::size_t n = rows.size() / std::size_t(dim);
  if (n < 2) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0;
  for (double b : nearest_distances(variables, dim, rows, rows, w, true, threads)) sum += b;
  return sum / double(n);
}

double mode_coverage(const std::vector<int>& sample_modes, const std::vector<int>& reference_modes) {
  const std::set<int> ref(reference_modes.begin(), reference_modes.end());
  if (ref.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::set<int> got(sample_modes.begin(), sample_modes.end());
  std::size_t hit = 0;
  for (int m : ref) hit += got.count(m);
  return double(hit) / double(ref.size());
}

}  // namespace dgcs::eval
