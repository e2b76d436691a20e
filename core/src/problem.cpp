#include "dgcs/problem/problem.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dgcs/error.h"
#include "dgcs/math/se3.h"

namespace dgcs {

const VariableInfo& Problem::variable(const std::string& name) const {
  for (const auto& v : variables_)
    if (v.name == name) return v;
  std::string known;
  for (const auto& v : variables_) known += (known.empty() ? "" : ", ") + v.name;
  throw Error("unknown variable '" + name + "' (the " + task() + " problem has: " + known + ")");
}

const char* row_unit_name(RowUnit unit) {
  switch (unit) {
    case RowUnit::kMetre: return "m";
    case RowUnit::kAngle: return "rad";
    case RowUnit::kHalfAngle: return "half_rad";
    case RowUnit::kMetreSquared: return "m2";
  }
  return "?";
}

void Problem::add_block(const std::string& family, const std::string& name, ConstraintType type, int rows,
                        int var_mask, RowUnit unit, double scale) {
  DGCS_CHECK(scale > 0 && std::isfinite(scale), "block " + name + ": the row scale must be positive and finite");
  BlockInfo b;
  b.unit = unit;
  b.scale = scale;
  b.family = family;
  b.name = name;
  b.type = type;
  b.rows = rows;
  for (int v = 0; v < int(variables_.size()) && v < 31; ++v)
    if (var_mask & (1 << v)) b.vars.push_back(v);
  blocks_.push_back(b);
}

void Problem::finalize_layout() {
  n_ = 0;
  for (auto& v : variables_) {
    v.offset = n_;
    n_ += v.size;
  }
  DGCS_CHECK(int(lower_.size()) == n_ && int(upper_.size()) == n_, "bounds must cover every variable component");
  m_ = 0;
  nnz_ = 0;
  for (auto& b : blocks_) {
    std::sort(b.vars.begin(), b.vars.end());
    b.row = m_;
    b.cols = 0;
    for (int v : b.vars) b.cols += variables_.at(v).size;
    b.jac_offset = nnz_;
    m_ += b.rows;
    nnz_ += b.rows * b.cols;
  }
}

void Problem::jacobian_structure(int* rows, int* cols) const {
  int k = 0;
  for (const auto& b : blocks_)
    for (int r = 0; r < b.rows; ++r)
      for (int v : b.vars)
        for (int c = 0; c < variables_[v].size; ++c) {
          rows[k] = b.row + r;
          cols[k] = variables_[v].offset + c;
          ++k;
        }
}

double ViolationReport::max_violation() const { return std::max({max_equality, max_inequality, max_bound}); }

ViolationReport check_violation(const Problem& problem, const double* x) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> f(problem.num_constraints());
  problem.evaluate(x, f.data(), nullptr);
  ViolationReport rep;
  for (const auto& b : problem.blocks()) {
    BlockViolation bv{b.name, b.family, b.type, b.rows, 0.0, -inf};
    for (int r = 0; r < b.rows; ++r) {
      const double v = f[b.row + r];
      double viol = std::isfinite(v) ? (b.type == ConstraintType::kEquality ? std::abs(v) : std::max(0.0, v)) : inf;
      bv.max_violation = std::max(bv.max_violation, viol);
      bv.max_value = std::isfinite(v) ? std::max(bv.max_value, v) : inf;
    }
    double& total = b.type == ConstraintType::kEquality ? rep.max_equality : rep.max_inequality;
    total = std::max(total, bv.max_violation);
    rep.blocks.push_back(bv);
  }
  const auto& lo = problem.lower();
  const auto& hi = problem.upper();
  for (const auto& v : problem.variables()) {
    double m = 0;
    for (int c = 0; c < v.size; ++c) {
      const double xi = x[v.offset + c];
      m = std::max(m, std::isfinite(xi) ? std::max({0.0, lo[v.offset + c] - xi, xi - hi[v.offset + c]}) : inf);
    }
    rep.bound_violation.push_back(m);
    rep.max_bound = std::max(rep.max_bound, m);
  }
  return rep;
}

std::vector<double> wrap_seed_yaws(const Problem& problem, const std::vector<double>& seed) {
  DGCS_CHECK(int(seed.size()) == problem.num_variables(), "wrap_seed_yaws: the seed's size is not the problem's");
  std::vector<double> s = seed;
  const auto& lo = problem.lower();
  const auto& hi = problem.upper();
  for (const auto& v : problem.variables()) {
    if (v.kind != "base_se2" || v.size != 3) continue;
    const int i = v.offset + 2;
    if (!std::isfinite(s[size_t(i)]) || (s[size_t(i)] >= lo[size_t(i)] && s[size_t(i)] <= hi[size_t(i)])) continue;
    const double mid = 0.5 * (lo[size_t(i)] + hi[size_t(i)]);
    if (!std::isfinite(mid)) continue;
    s[size_t(i)] = angle_nearest(s[size_t(i)], mid);
  }
  return s;
}

}  // namespace dgcs
