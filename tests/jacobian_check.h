// Analytic Jacobians against finite differences, shared by the constraint tests
// (test_mobile_rows.cpp, test_handover_constraints.cpp, test_assembly_constraints.cpp).
//
// The rule, per entry a = dphi_r/dx_j (h = 1e-6):
//   - the central difference (f(x+h) - f(x-h)) / 2h must match: |fd - a| <= 1e-5 + 1e-5 |a|;
//   - else the entry is a kink (the function switches branch, nearest sphere or pair, face
//     region, grasp axis, inside [x - h, x + h]) only when the two one-sided differences
//     disagree with each other, |fwd - bwd| > 1e-4 + 1e-4 |a|, and a matches one of them within
//     1e-4 + 1e-4 |a|. A smooth function's one-sided differences differ by h |f''| only (~1e-6
//     for the curvatures here), so a smooth but wrong entry cannot pass as a kink: its error,
//     the central difference's, is reported (a planted error of 5e-5 is caught: test_mobile_rows).
//     A kink whose two slopes differ by little (at an active min-over-spheres row of a projected
//     solution two spheres often touch at once: slopes 6.6e-5 apart were seen) also counts when
//     the one-sided differences disagree by more than the central tolerance (1e-5) and a matches
//     one of them within that same tolerance, *and* the gap persists at a ten times smaller step
//     (kNearKink, confirmed by check_fd_entries): a kink's two slopes keep their gap as h shrinks,
//     a smooth row's gap h |f''| shrinks with h, so a strongly curved smooth row cannot pass a
//     wrong entry as a kink.
//   - anything else is a mismatch; the worst mismatch error is returned.
// Kinks are counted so that the tests can keep their number small at random points.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "dgcs/problem/problem.h"

namespace dgcs::test {

struct FdTolerance {
  double h = 1e-6;
  double central_abs = 1e-5, central_rel = 1e-5;
  double one_sided_abs = 1e-4, one_sided_rel = 1e-4;
};

enum class FdVerdict { kMatch, kKink, kNearKink, kMismatch };  // kNearKink: to be confirmed at h / 10

// One entry: a the analytic value, f0 = f(x), fp = f(x + h), fm = f(x - h). *err: the error that
// counts (the central difference's) for a mismatch, else 0.
inline FdVerdict fd_verdict(double a, double f0, double fp, double fm, const FdTolerance& tol, double* err) {
  *err = 0;
  const double central = (fp - fm) / (2 * tol.h);
  const double e = std::abs(central - a);
  if (e <= tol.central_abs + tol.central_rel * std::abs(a)) return FdVerdict::kMatch;
  const double fwd = (fp - f0) / tol.h, bwd = (f0 - fm) / tol.h;
  const double one_tol = tol.one_sided_abs + tol.one_sided_rel * std::abs(a);
  const double central_tol = tol.central_abs + tol.central_rel * std::abs(a);
  const double gap = std::abs(fwd - bwd), nearest = std::min(std::abs(fwd - a), std::abs(bwd - a));
  if (gap > one_tol && nearest <= one_tol) return FdVerdict::kKink;
  *err = e;  // the error should the near-slope kink below not be confirmed
  if (gap > central_tol && nearest <= central_tol) return FdVerdict::kNearKink;
  return FdVerdict::kMismatch;
}

struct FdResult {
  int entries = 0, kinks = 0;
  double worst = 0;      // the largest mismatch error
  int worst_row = -1, worst_col = -1;
  std::string where;     // filled by the callers that know the rows' names
};

// values(x, f): the m values at x. The analytic Jacobian as entries (rows[e], cols[e], J[e]) at x
// (every entry of the structure is checked, zeros included).
inline FdResult check_fd_entries(const std::function<void(const double*, double*)>& values,
                                 const std::vector<double>& x, int m, const std::vector<int>& rows,
                                 const std::vector<int>& cols, const std::vector<double>& J,
                                 const FdTolerance& tol = {}) {
  const int n = int(x.size());
  std::vector<double> f(m), fp(m), fm(m);
  values(x.data(), f.data());
  std::vector<std::vector<int>> by_col(n);
  for (size_t e = 0; e < cols.size(); ++e) by_col[cols[e]].push_back(int(e));
  FdResult res;
  for (int j = 0; j < n; ++j) {
    if (by_col[j].empty()) continue;
    auto xp = x, xm = x;
    xp[j] += tol.h;
    xm[j] -= tol.h;
    values(xp.data(), fp.data());
    values(xm.data(), fm.data());
    std::vector<double> fp10, fm10;  // at x +- h / 10, evaluated when a near-slope kink needs it
    for (int e : by_col[j]) {
      const int r = rows[e];
      ++res.entries;
      double err;
      FdVerdict v = fd_verdict(J[e], f[r], fp[r], fm[r], tol, &err);
      if (v == FdVerdict::kNearKink) {
        if (fp10.empty()) {
          fp10.resize(size_t(m));
          fm10.resize(size_t(m));
          auto xp10 = x, xm10 = x;
          xp10[j] += tol.h / 10;
          xm10[j] -= tol.h / 10;
          values(xp10.data(), fp10.data());
          values(xm10.data(), fm10.data());
        }
        const double gap = std::abs((fp[r] - f[r]) - (f[r] - fm[r])) / tol.h;
        const double gap10 = std::abs((fp10[size_t(r)] - f[r]) - (f[r] - fm10[size_t(r)])) / (tol.h / 10);
        v = gap10 > 0.5 * gap ? FdVerdict::kKink : FdVerdict::kMismatch;  // a smooth row's gap falls to ~gap / 10
      }
      if (v == FdVerdict::kKink) ++res.kinks;
      if (v == FdVerdict::kMismatch && err > res.worst) {
        res.worst = err;
        res.worst_row = r;
        res.worst_col = j;
      }
    }
  }
  return res;
}

// A problem at x; `plant` (optional) changes the analytic Jacobian before the check (the tests
// of the check itself plant an error).
inline FdResult check_fd(const Problem& P, const std::vector<double>& x,
                         const std::function<void(std::vector<double>& J)>& plant = nullptr) {
  const int m = P.num_constraints(), nnz = P.jacobian_nnz();
  std::vector<double> f(m), J(nnz);
  std::vector<int> rows(nnz), cols(nnz);
  P.jacobian_structure(rows.data(), cols.data());
  P.evaluate(x.data(), f.data(), J.data());
  if (plant) plant(J);
  FdResult res = check_fd_entries([&P](const double* xx, double* ff) { P.evaluate(xx, ff, nullptr); }, x, m, rows,
                                  cols, J);
  if (res.worst_row >= 0)
    for (const auto& b : P.blocks())
      if (res.worst_row >= b.row && res.worst_row < b.row + b.rows)
        res.where = b.name + " / column " + std::to_string(res.worst_col);
  return res;
}

}  // namespace dgcs::test
