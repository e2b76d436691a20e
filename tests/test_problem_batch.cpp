// The analytic term for any task (backend.h, ProblemBatch) on the CPU backend:
//  - with unit scales it is bit-identical to the Pick-and-Place term `dgcs train` used before
//    (float(dgcs::nn::problem_violation_sq), float(grad)) on real rows: the hand-made exact
//    solution, mode seeds of the dataset sequence and Rand seeds of sampled scenes;
//  - scaled, sq and grad agree with an independent per-block reference and grad with central
//    differences of sq, for every task;
//  - the same bits for any number of threads; prepare refuses what it cannot batch.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "dgcs/cpu/cpu_backend.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/scenes/task.h"
#include "fixtures.h"

using namespace dgcs;

namespace {

// Rows of a task's scenes like those the networks see: mode seeds (the dataset sequence's
// starting points), Rand seeds (the reference point perturbed) and points perturbed further.
struct Rows {
  std::vector<std::unique_ptr<Problem>> problems;
  std::vector<const Problem*> ptrs;
  std::vector<float> x;
  std::vector<int> instance;
  int n = 0;
};

Rows make_rows(const std::string& task, int scenes, int per_scene, std::uint64_t seed) {
  const TaskSpec& spec = task_spec(task);
  Rows R;
  PhiloxStream rng(seed, 7);
  for (int s = 0; s < scenes; ++s) {
    R.problems.push_back(spec.make_problem(spec.sample_scene(std::uint64_t(100 + s))));
    R.ptrs.push_back(R.problems.back().get());
  }
  R.n = R.problems[0]->num_variables();
  for (int s = 0; s < scenes; ++s) {
    const Problem& P = *R.problems[size_t(s)];
    const auto modes = spec.modes(P);
    for (int k = 0; k < per_scene; ++k) {
      std::vector<double> x;
      if (k % 3 == 0) {
        x = spec.mode_seed(P, modes[size_t(k) % modes.size()], rng);
      } else {
        x = spec.reference_point(P);
        const double spread = k % 3 == 1 ? 0.05 : 0.5;
        for (int i = 0; i < R.n; ++i) x[size_t(i)] += spread * rng.uniform(-1, 1);
      }
      for (double v : x) R.x.push_back(float(v));
      R.instance.push_back(s);
    }
  }
  return R;
}

// The scaled squared violation of one row, written independently of the backend: per block,
// dense J from evaluate(), inequality rows max(0, phi), sum of (s phi)^2 and 2 s^2 phi J.
double reference_sq(const Problem& P, const std::vector<double>& x, std::vector<double>* grad) {
  const int n = P.num_variables(), m = P.num_constraints(), nnz = P.jacobian_nnz();
  std::vector<double> f(static_cast<size_t>(m)), J(static_cast<size_t>(nnz));
  P.evaluate(x.data(), f.data(), J.data());
  if (grad) grad->assign(size_t(n), 0.0);
  double sq = 0;
  for (const BlockInfo& b : P.blocks())
    for (int r = 0; r < b.rows; ++r) {
      double phi = f[size_t(b.row + r)];
      if (b.type == ConstraintType::kInequality && phi < 0) phi = 0;
      sq += (b.scale * phi) * (b.scale * phi);
      if (!grad) continue;
      int c = 0;
      for (int v : b.vars)
        for (int k = 0; k < P.variables()[size_t(v)].size; ++k, ++c)
          (*grad)[size_t(P.variables()[size_t(v)].offset + k)] +=
              2 * b.scale * b.scale * phi * J[size_t(b.jac_offset + r * b.cols + c)];
    }
  return sq;
}

}  // namespace

TEST(ProblemBatch, UnitScalesAreBitIdenticalToTheOldPickPlaceTerm) {
  Rows R = make_rows("pick-place", 4, 48, 3);
  // the hand-made exact solution too (sq = 0 up to rounding, every inequality inactive)
  const auto ex = test::hand_made_pick_place();
  R.problems.push_back(std::make_unique<PickPlaceProblem>(ex.scene));
  R.ptrs.push_back(R.problems.back().get());
  for (double v : ex.x) R.x.push_back(float(v));
  R.instance.push_back(int(R.ptrs.size()) - 1);
  const int batch = int(R.instance.size()), n = R.n;
  // the old term of apps/dgcs/cmd_train.cpp (PickPlaceTerm::evaluate), row by row
  std::vector<float> sq_old(static_cast<size_t>(batch)), g_old(static_cast<size_t>(batch) * n);
  for (int b = 0; b < batch; ++b) {
    std::vector<double> xd(static_cast<size_t>(n)), gd(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) xd[size_t(k)] = R.x[size_t(b) * n + k];
    sq_old[size_t(b)] = float(nn::problem_violation_sq(*R.ptrs[size_t(R.instance[size_t(b)])], xd.data(), gd.data()));
    for (int k = 0; k < n; ++k) g_old[size_t(b) * n + k] = float(gd[size_t(k)]);
  }
  int nonzero = 0;
  for (float v : sq_old) nonzero += v > 0;
  EXPECT_GE(nonzero, batch / 2) << "the rows should mostly violate something";
  for (int threads : {1, 3}) {
    const cpu::CpuBackend cpu(threads);
    BatchOptions opt;
    opt.unit_scales = true;
    const auto pb = cpu.prepare(R.ptrs, opt);
    EXPECT_FALSE(pb->scaled());
    EXPECT_EQ(pb->instances(), int(R.ptrs.size()));
    EXPECT_EQ(pb->num_variables(), n);
    std::vector<float> sq(static_cast<size_t>(batch)), g(static_cast<size_t>(batch) * n);
    pb->violation_sq(R.x.data(), R.instance.data(), batch, sq.data(), g.data(), nullptr);
    EXPECT_EQ(0, std::memcmp(sq.data(), sq_old.data(), sq.size() * sizeof(float))) << threads << " threads";
    EXPECT_EQ(0, std::memcmp(g.data(), g_old.data(), g.size() * sizeof(float))) << threads << " threads";
    // values only: the same sq
    std::vector<float> sq2(static_cast<size_t>(batch));
    pb->violation_sq(R.x.data(), R.instance.data(), batch, sq2.data(), nullptr, nullptr);
    EXPECT_EQ(0, std::memcmp(sq2.data(), sq_old.data(), sq.size() * sizeof(float)));
  }
}

TEST(ProblemBatch, ScaledTermMatchesReferenceAndFiniteDifferencesForEveryTask) {
  for (const char* task : {"pick-place", "handover", "assembly"}) {
    SCOPED_TRACE(task);
    Rows R = make_rows(task, 3, 12, 11);
    const int batch = int(R.instance.size()), n = R.n;
    const cpu::CpuBackend cpu(2);
    const auto pb = cpu.prepare(R.ptrs);
    EXPECT_TRUE(pb->scaled());
    std::vector<float> sq(static_cast<size_t>(batch)), g(static_cast<size_t>(batch) * n);
    pb->violation_sq(R.x.data(), R.instance.data(), batch, sq.data(), g.data(), nullptr);
    int fd_checked = 0, kinks = 0;
    for (int b = 0; b < batch; ++b) {
      const Problem& P = *R.ptrs[size_t(R.instance[size_t(b)])];
      std::vector<double> x(static_cast<size_t>(n)), scale(size_t(P.num_constraints()));
      for (int k = 0; k < n; ++k) x[size_t(k)] = R.x[size_t(b) * n + k];
      for (const BlockInfo& blk : P.blocks())
        for (int r = 0; r < blk.rows; ++r) scale[size_t(blk.row + r)] = blk.scale;
      std::vector<double> gref, grow(static_cast<size_t>(n));
      const double sref = reference_sq(P, x, &gref);
      const double srow = cpu::violation_sq_row(P, scale.data(), x.data(), grow.data());
      EXPECT_NEAR(srow, sref, 1e-12 * (1 + sref));
      EXPECT_EQ(sq[size_t(b)], float(srow));
      for (int k = 0; k < n; ++k) {
        EXPECT_NEAR(grow[size_t(k)], gref[size_t(k)], 1e-10 * (1 + std::abs(gref[size_t(k)]))) << "row " << b << " x" << k;
        EXPECT_EQ(g[size_t(b) * n + k], float(grow[size_t(k)]));
      }
      // central differences of sq (a kink of a piecewise row inside [x - h, x + h] is allowed
      // when the one-sided differences disagree and the analytic value matches one of them)
      const double h = 1e-6;
      for (int k = 0; k < n; ++k) {
        auto xp = x, xm = x;
        xp[size_t(k)] += h;
        xm[size_t(k)] -= h;
        const double fp = reference_sq(P, xp, nullptr), fm = reference_sq(P, xm, nullptr);
        const double central = (fp - fm) / (2 * h), a = grow[size_t(k)];
        // rounding of the difference quotient: ~eps sq / h = 2.2e-10 sq
        const double tol = 1e-5 * (1 + std::abs(a)) + 1e-8 * (1 + srow);
        if (std::abs(central - a) <= tol) {
          ++fd_checked;
          continue;
        }
        const double fwd = (fp - srow) / h, bwd = (srow - fm) / h;
        // a kink (a piece switches inside [x - h, x + h]): a is near one one-sided difference and
        // the two differ by more than 4x that distance. A smooth function's one-sided differences
        // agree within ~h |f''| ~ 1e-6, so a smooth but wrong entry (both off by its error e)
        // passes only if 1e-6 > 4 e, i.e. when the central difference already matches.
        const double near = std::min(std::abs(fwd - a), std::abs(bwd - a));
        const bool kink = near <= 1e-4 * (1 + std::abs(a)) && std::abs(fwd - bwd) > 4 * near;
        ++kinks;
        EXPECT_TRUE(kink) << "row " << b << " x" << k << ": analytic " << a << " central " << central << " fwd " << fwd << " bwd " << bwd
                          << " sq " << srow << " (" << P.task() << ")";
      }
    }
    EXPECT_GT(fd_checked, batch * n * 9 / 10);
    // each counted kink passed the one-sided test above; the piecewise rows (nearest sphere, pair
    // or corner, the footprint's outermost corner, the grasp axis) switch inside [x - h, x + h]
    // at a few percent of the entries of these rows
    EXPECT_LE(kinks, batch * n / 20) << "kinks at random points should be rare";
  }
}

TEST(ProblemBatch, ScalesFollowTheRowUnits) {
  // 1 cm reads as 0.01; so do 1 degree of an angle row and of a quaternion-vector row
  EXPECT_NEAR(kAngleRowScale * (3.14159265358979323846 / 180), 0.01, 1e-15);
  EXPECT_NEAR(kHalfAngleRowScale * std::sin(0.5 * 3.14159265358979323846 / 180), 0.01, 2e-7);
  for (const char* task : {"pick-place", "handover", "assembly"}) {
    const TaskSpec& spec = task_spec(task);
    const auto P = spec.make_problem(spec.sample_scene(5));
    for (const BlockInfo& b : P->blocks()) {
      SCOPED_TRACE(std::string(task) + " " + b.name);
      const bool orientation = b.family.find("orientation") != std::string::npos;
      const bool angle = b.family.find("quat_norm") != std::string::npos || b.family == "place_upright" ||
                         b.family == "grasp_axis" || b.family == "assembly_axis" || b.family == "assembly_axis_sign";
      if (orientation) {
        EXPECT_EQ(b.unit, RowUnit::kHalfAngle);
        EXPECT_DOUBLE_EQ(b.scale, kHalfAngleRowScale);
      } else if (angle) {
        EXPECT_EQ(b.unit, RowUnit::kAngle);
        EXPECT_DOUBLE_EQ(b.scale, kAngleRowScale);
      } else if (b.unit == RowUnit::kMetreSquared) {
        EXPECT_EQ(b.family, "grasp_on_face");
        EXPECT_GT(b.scale, 5.0);   // 1 / (2 l), l of a few cm
        EXPECT_LT(b.scale, 100.0);
      } else {
        EXPECT_EQ(b.unit, RowUnit::kMetre);
        EXPECT_EQ(b.scale, 1.0);
      }
    }
  }
}

TEST(ProblemBatch, PrepareRefusesWhatItCannotBatch) {
  const cpu::CpuBackend cpu(1);
  const auto a = task_spec("pick-place").make_problem(task_spec("pick-place").sample_scene(1));
  const auto b = task_spec("handover").make_problem(task_spec("handover").sample_scene(1));
  const auto c = task_spec("assembly").make_problem(task_spec("assembly").sample_scene(1));
  auto refused = [&](const std::vector<const Problem*>& ps, const char* word) {
    try {
      cpu.prepare(ps);
      ADD_FAILURE() << "accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
    }
  };
  refused({}, "no problems");
  refused({a.get(), nullptr}, "null");
  refused({a.get(), b.get()}, "mixed tasks");
  refused({b.get(), c.get()}, "mixed tasks");
  const auto pb = cpu.prepare({a.get()});
  std::vector<float> x(size_t(a->num_variables())), sq(1);
  const int bad = 1;
  EXPECT_THROW(pb->violation_sq(x.data(), &bad, 1, sq.data(), nullptr, nullptr), Error);
  const int good = 0;
  int dummy = 0;
  EXPECT_THROW(pb->violation_sq(x.data(), &good, 1, sq.data(), nullptr, &dummy), Error);
}

// The bound rows (BatchOptions::bound_weights): on handover rows whose bases leave their box, the
// term is the constraint rows' plus sum_k (s_k v_k)^2 computed here by hand (the base yaw compared
// 2 pi k away, nearest its bounds' middle), its gradient matches central differences, a base
// inside its box (any multiple of 2 pi in the yaw) adds nothing, and bad weights are refused.
TEST(ProblemBatch, BoundRowsAddTheBoxViolationOfTheBases) {
  Rows R = make_rows("handover", 2, 6, 13);
  const int batch = int(R.instance.size()), n = R.n;
  const Problem& P0 = *R.ptrs[0];
  const VariableInfo& ra = P0.variable("r_a");
  const cpu::CpuBackend cpu(2);
  BatchOptions with;
  with.bound_weights.assign(P0.variables().size(), 0.0);
  with.bound_weights[size_t(&ra - P0.variables().data())] = 2.0;  // r_a only, weight 2
  const auto plain = cpu.prepare(R.ptrs), bounded = cpu.prepare(R.ptrs, with);
  // move r_a: in x and y out of the box by 0.1 and 0.2 m, the yaw by 2 pi + 0.3 rad past its upper bound
  std::vector<float> x = R.x;
  std::vector<double> expect_extra(static_cast<size_t>(batch));
  for (int b = 0; b < batch; ++b) {
    const Problem& P = *R.ptrs[size_t(R.instance[size_t(b)])];
    float* xb = x.data() + size_t(b) * n + ra.offset;
    const double* lo = P.lower().data() + ra.offset;
    const double* hi = P.upper().data() + ra.offset;
    ASSERT_TRUE(std::isfinite(lo[0]) && std::isfinite(hi[2])) << "the base box must be finite";
    const int mode = b % 3;  // 0: out of the box; 1: inside, yaw + 2 pi; 2: inside, yaw - 4 pi
    if (mode == 0) {
      xb[0] = float(lo[0] - 0.1);
      xb[1] = float(hi[1] + 0.2);
      xb[2] = float(hi[2] + 0.3 + 6.283185307179586);
    } else {
      xb[0] = float(0.5 * (lo[0] + hi[0]));
      xb[1] = float(0.5 * (lo[1] + hi[1]));
      xb[2] = float(0.5 * (lo[2] + hi[2]) + (mode == 1 ? 6.283185307179586 : -12.566370614359172));
    }
    if (mode == 0) {
      const double v0 = lo[0] - double(xb[0]), v1 = double(xb[1]) - hi[1];
      const double v2 = double(xb[2]) - 6.283185307179586 - hi[2];
      expect_extra[size_t(b)] = (2 * v0) * (2 * v0) + (2 * v1) * (2 * v1) + (2 * kAngleRowScale * v2) * (2 * kAngleRowScale * v2);
    }
  }
  std::vector<float> sq0(static_cast<size_t>(batch)), sq1(static_cast<size_t>(batch)), g1(static_cast<size_t>(batch) * n);
  plain->violation_sq(x.data(), R.instance.data(), batch, sq0.data(), nullptr, nullptr);
  bounded->violation_sq(x.data(), R.instance.data(), batch, sq1.data(), g1.data(), nullptr);
  for (int b = 0; b < batch; ++b) {
    const double extra = double(sq1[size_t(b)]) - double(sq0[size_t(b)]);
    EXPECT_NEAR(extra, expect_extra[size_t(b)], 1e-5 * (1 + sq1[size_t(b)])) << "row " << b;
    if (b % 3 == 0) {
      EXPECT_GT(expect_extra[size_t(b)], 0.1);
    } else {
      EXPECT_EQ(sq1[size_t(b)], sq0[size_t(b)]) << "row " << b << ": a base inside its box adds nothing";
    }
  }
  // the gradient of the bounded term against central differences of it, in the base's columns;
  // the backend's float gradient is the constraint rows' plus it
  std::vector<float> g0(static_cast<size_t>(batch) * n), s0(static_cast<size_t>(batch));
  plain->violation_sq(x.data(), R.instance.data(), batch, s0.data(), g0.data(), nullptr);
  for (int b = 0; b < batch; b += 3) {
    for (int k = ra.offset; k < ra.offset + 3; ++k) {
      std::vector<double> xd(static_cast<size_t>(n)), gd(static_cast<size_t>(n), 0.0);
      for (int j = 0; j < n; ++j) xd[size_t(j)] = x[size_t(b) * n + j];
      const Problem& P = *R.ptrs[size_t(R.instance[size_t(b)])];
      const BoundColumns bc = bound_columns(P, with);
      const double h = 1e-6;
      auto f = [&](double dx) {
        std::vector<double> xx = xd;
        xx[size_t(k)] += dx;
        return bound_violation_sq(bc, P.lower().data(), P.upper().data(), xx.data(), nullptr);
      };
      bound_violation_sq(bc, P.lower().data(), P.upper().data(), xd.data(), gd.data());
      const double central = (f(h) - f(-h)) / (2 * h);
      EXPECT_NEAR(gd[size_t(k)], central, 1e-5 * (1 + std::abs(central))) << "row " << b << " column " << k;
      EXPECT_NEAR(double(g1[size_t(b) * n + k]), double(g0[size_t(b) * n + k]) + gd[size_t(k)], 1e-4 * (1 + std::abs(gd[size_t(k)])));
    }
  }
  BatchOptions wrong;
  wrong.bound_weights = {1.0};
  EXPECT_THROW(cpu.prepare(R.ptrs, wrong), Error);
  wrong.bound_weights.assign(P0.variables().size(), -1.0);
  EXPECT_THROW(cpu.prepare(R.ptrs, wrong), Error);
}
