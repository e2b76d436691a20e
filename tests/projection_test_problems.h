// Small Problems for the projection tests: a cheap sphere-and-halfspace problem, and variants
// that misbehave on purpose (NaN, throwing, SIGSEGV, hanging, slow, infeasible).
#pragma once

#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "dgcs/problem/problem.h"

namespace dgcs::test {

enum class Misbehave { kNone, kNaN, kThrow, kSegvOnMagic, kHangOnMagic, kSlow, kInfeasible };

// n variables x; E: |x|^2 - 1 = 0 (the unit sphere); I: 0.2 - x0 <= 0 (x0 >= 0.2).
// kInfeasible adds E: x0 - 2 = 0, which contradicts the sphere.
// kSegvOnMagic / kHangOnMagic misbehave only when x[0] == kMagic exactly (the seed's value).
class SphereProblem final : public Problem {
 public:
  static constexpr double kMagic = 7.0;
  explicit SphereProblem(int n = 3, Misbehave mode = Misbehave::kNone) : mode_(mode) {
    VariableInfo v;
    v.name = "x";
    v.kind = "vector";
    v.meaning = "a point in R^n";
    v.size = n;
    variables_ = {v};
    BlockInfo sphere;
    sphere.name = sphere.family = "sphere";
    sphere.type = ConstraintType::kEquality;
    sphere.rows = 1;
    sphere.vars = {0};
    BlockInfo half = sphere;
    half.name = half.family = "halfspace";
    half.type = ConstraintType::kInequality;
    blocks_ = {sphere, half};
    if (mode == Misbehave::kInfeasible) {
      BlockInfo fix = sphere;
      fix.name = fix.family = "x0_is_2";
      blocks_.push_back(fix);
    }
    lower_.assign(size_t(n), -10.0);
    upper_.assign(size_t(n), 10.0);
    finalize_layout();
  }
  std::string task() const override { return "sphere"; }

  void evaluate(const double* x, double* f, double* jac) const override { eval(x, f, jac); }
  void evaluate(const float* x, float* f, float* jac) const override { eval(x, f, jac); }

 private:
  template <class T>
  void eval(const T* x, T* f, T* jac) const {
    const int n = num_variables();
    if (mode_ == Misbehave::kSegvOnMagic && x[0] == T(kMagic)) ::raise(SIGSEGV);
    if (mode_ == Misbehave::kHangOnMagic && x[0] == T(kMagic)) ::sleep(30);
    if (mode_ == Misbehave::kThrow) throw std::runtime_error("test problem throws");
    if (mode_ == Misbehave::kSlow) ::usleep(20000);
    T s = 0;
    for (int i = 0; i < n; ++i) s += x[i] * x[i];
    f[0] = s - 1;
    f[1] = T(0.2) - x[0];
    if (mode_ == Misbehave::kInfeasible) f[2] = x[0] - 2;
    if (mode_ == Misbehave::kNaN) f[0] = std::numeric_limits<T>::quiet_NaN();
    if (jac) {
      for (int i = 0; i < n; ++i) jac[i] = 2 * x[i];
      for (int i = 0; i < n; ++i) jac[n + i] = i == 0 ? T(-1) : T(0);
      if (mode_ == Misbehave::kInfeasible)
        for (int i = 0; i < n; ++i) jac[2 * n + i] = i == 0 ? T(1) : T(0);
    }
  }
  Misbehave mode_;
};

}  // namespace dgcs::test
