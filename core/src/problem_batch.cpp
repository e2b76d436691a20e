// The checks shared by every backend's Backend::prepare (backend.h), and the bound rows of the
// analytic term (BatchOptions::bound_weights).
#include <cmath>
#include <string>

#include "dgcs/backend.h"
#include "dgcs/error.h"
#include "dgcs/math/se3.h"

namespace dgcs {

void check_batch_problems(const std::vector<const Problem*>& problems, const char* backend) {
  const std::string who = std::string(backend) + " backend: prepare";
  if (problems.empty()) throw Error(who + ": no problems given");
  for (size_t i = 0; i < problems.size(); ++i)
    if (!problems[i]) throw Error(who + ": problem " + std::to_string(i) + " is null");
  const Problem& p0 = *problems[0];
  for (size_t i = 1; i < problems.size(); ++i) {
    const Problem& p = *problems[i];
    if (p.task() != p0.task())
      throw Error(who + ": mixed tasks (problem 0 is " + p0.task() + ", problem " + std::to_string(i) + " is " +
                  p.task() + "): one batch holds one task");
    if (p.num_variables() != p0.num_variables())
      throw Error(who + ": problem " + std::to_string(i) + " has " + std::to_string(p.num_variables()) +
                  " variables, problem 0 has " + std::to_string(p0.num_variables()));
  }
}

BoundColumns bound_columns(const Problem& problem, const BatchOptions& options) {
  BoundColumns c;
  const int n = problem.num_variables();
  c.scale.assign(size_t(n), 0.0);
  c.angle.assign(size_t(n), 0);
  if (options.bound_weights.empty()) return c;
  const auto& vars = problem.variables();
  if (options.bound_weights.size() != vars.size())
    throw Error("bound_weights: " + std::to_string(options.bound_weights.size()) + " weights for the " +
                std::to_string(vars.size()) + " variables of the " + problem.task() + " problem");
  for (size_t v = 0; v < vars.size(); ++v) {
    const double w = options.bound_weights[v];
    if (!(std::isfinite(w) && w >= 0))
      throw Error("bound_weights: the weight of " + vars[v].name + " must be finite and >= 0, it is " + std::to_string(w));
    if (w == 0) continue;
    for (int k = 0; k < vars[v].size; ++k) {
      const int col = vars[v].offset + k;
      const double lo = problem.lower()[size_t(col)], hi = problem.upper()[size_t(col)];
      if (!std::isfinite(lo) && !std::isfinite(hi)) continue;
      const bool angle = vars[v].kind == "base_se2" && k == 2;
      c.angle[size_t(col)] = angle && std::isfinite(lo) && std::isfinite(hi);
      c.scale[size_t(col)] = w * (angle && !options.unit_scales ? kAngleRowScale : 1.0);
      c.any = true;
    }
  }
  return c;
}

double bound_violation_sq(const BoundColumns& cols, const double* lower, const double* upper, const double* x,
                          double* grad) {
  double sq = 0;
  for (size_t k = 0; k < cols.scale.size(); ++k) {
    const double s = cols.scale[k];
    if (s == 0) continue;
    double xk = x[k];
    if (cols.angle[k]) xk = angle_nearest(xk, 0.5 * (lower[k] + upper[k]));  // nearest the bounds' middle
    double v = 0, dv = 0;
    if (xk < lower[k]) v = lower[k] - xk, dv = -1;
    else if (xk > upper[k]) v = xk - upper[k], dv = 1;
    else if (!(xk == xk)) v = xk;  // NaN propagates, as in the constraint rows' sum
    sq += (s * v) * (s * v);
    if (grad && dv != 0) grad[k] += 2 * s * s * v * dv;
  }
  return sq;
}

}  // namespace dgcs
