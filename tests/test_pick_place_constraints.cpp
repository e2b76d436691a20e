// The Pick-and-Place constraints: every block's Jacobian against central differences (random
// points, near contact, near joint limits), float against double, the hand-built solution
// feasible and perturbations of it not, and the layout (each block touches its variables).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "dgcs/error.h"
#include "dgcs/problem/pick_place_problem.h"
#include "fixtures.h"

using namespace dgcs;

namespace {

struct FdResult {
  int entries = 0, kinks = 0;
  double worst = 0;
  std::string worst_where;
};

// Compares the analytic Jacobian with central differences (h = 1e-6, tolerance 1e-5 absolute
// + 1e-5 relative). These functions are piecewise differentiable (a nearest sphere, a face
// region of a box, the grasp axis): where central differences straddle a switch, the analytic
// value must match one of the one-sided differences instead; such entries are counted as kinks.
FdResult check_fd(const Problem& P, const std::vector<double>& x) {
  const int m = P.num_constraints(), nnz = P.jacobian_nnz();
  std::vector<double> f(m), J(nnz), fp(m), fm(m), f0(m);
  std::vector<int> rows(nnz), cols(nnz);
  P.jacobian_structure(rows.data(), cols.data());
  P.evaluate(x.data(), f.data(), J.data());
  FdResult res;
  const double h = 1e-6;
  for (int j = 0; j < P.num_variables(); ++j) {
    auto xp = x, xm = x;
    xp[j] += h;
    xm[j] -= h;
    P.evaluate(xp.data(), fp.data(), nullptr);
    P.evaluate(xm.data(), fm.data(), nullptr);
    for (int e = 0; e < nnz; ++e) {
      if (cols[e] != j) continue;
      const int r = rows[e];
      const double fd = (fp[r] - fm[r]) / (2 * h);
      const double tol = 1e-5 + 1e-5 * std::abs(J[e]);
      ++res.entries;
      double err = std::abs(fd - J[e]);
      if (err > tol) {
        const double fwd = (fp[r] - f[r]) / h, bwd = (f[r] - fm[r]) / h;
        const double one_sided = std::min(std::abs(fwd - J[e]), std::abs(bwd - J[e]));
        if (one_sided <= 1e-4 + 1e-4 * std::abs(J[e])) {
          ++res.kinks;
          continue;
        }
        err = one_sided;
      }
      if (err > res.worst) {
        res.worst = err;
        for (const auto& b : P.blocks())
          if (r >= b.row && r < b.row + b.rows) res.worst_where = b.name + " / column " + std::to_string(j);
      }
    }
  }
  return res;
}

}  // namespace

TEST(PickPlaceConstraints, LayoutNamesVariablesAndSparsity) {
  const auto hm = test::hand_made_pick_place();
  PickPlaceProblem P(hm.scene);
  EXPECT_EQ(P.num_variables(), 28);
  ASSERT_EQ(P.variables().size(), 4u);
  EXPECT_EQ(P.variable("q2").offset, 21);
  EXPECT_THROW(P.variable("q3"), Error);
  // every family is present, each block touches only what it should
  std::set<std::string> families;
  for (const auto& b : P.blocks()) {
    families.insert(b.family);
    if (b.family == "collision_pick") { EXPECT_EQ(b.vars, std::vector<int>{2}); }
    if (b.family == "collision_place") { EXPECT_EQ(b.vars, std::vector<int>{3}); }
    if (b.family == "place_position") { EXPECT_EQ(b.vars, (std::vector<int>{0, 1, 3})); }
    if (b.family == "pick_orientation") { EXPECT_EQ(b.vars, (std::vector<int>{1, 2})); }
    if (b.family.rfind("grasp", 0) == 0) { EXPECT_EQ(b.vars, std::vector<int>{1}); }
  }
  EXPECT_EQ(families.size(), size_t(pick_place::kNumBlockKinds));
  // the Jacobian is sparse: far fewer values than rows x columns
  EXPECT_LT(P.jacobian_nnz(), P.num_constraints() * P.num_variables() * 2 / 5);
  // the sampling order P(p) P(t|p) P(q1|t) P(q2|t,p)
  ASSERT_EQ(P.sampling_order().size(), 4u);
  EXPECT_EQ(P.sampling_order()[3].variable, "q2");
  EXPECT_EQ(P.sampling_order()[3].parents, (std::vector<std::string>{"t", "p"}));
}

TEST(PickPlaceConstraints, HandBuiltSolutionIsFeasible) {
  const auto hm = test::hand_made_pick_place();
  PickPlaceProblem P(hm.scene);
  const auto rep = check_violation(P, hm.x.data());
  for (const auto& b : rep.blocks) EXPECT_LE(b.max_violation, 1e-9) << b.name << " value " << b.max_value;
  EXPECT_TRUE(rep.feasible(1e-9));
  EXPECT_EQ(rep.max_bound, 0.0);
}

TEST(PickPlaceConstraints, PerturbedSolutionsAreInfeasibleInTheRightBlock) {
  const auto hm = test::hand_made_pick_place();
  PickPlaceProblem P(hm.scene);
  auto violated = [&](std::vector<double> x) {
    std::set<std::string> fams;
    for (const auto& b : check_violation(P, x.data()).blocks)
      if (b.max_violation > 1e-6) fams.insert(b.family);
    return fams;
  };
  auto x = hm.x;
  x[14 + 3] += 0.05;  // bend the elbow at the pick: the TCP leaves the object
  EXPECT_TRUE(violated(x).count("pick_position"));
  x = hm.x;
  x[21 + 6] += 0.3;  // turn the wrist at the place: orientation disagrees
  EXPECT_TRUE(violated(x).count("place_orientation"));
  x = hm.x;
  x[0] += 0.3;  // move the placement out of the goal region (and away from the TCP)
  EXPECT_TRUE(violated(x).count("place_in_goal"));
  x = hm.x;
  x[8] += 0.01;  // the TCP off the middle between the faces
  EXPECT_TRUE(violated(x).count("grasp_center"));
  x = hm.x;
  x[3] *= 1.01;  // quaternion not unit
  EXPECT_TRUE(violated(x).count("p_quat_norm"));
  x = hm.x;
  x[14 + 1] = 2.0;  // beyond joint 2's limit: a bound violation
  EXPECT_GT(check_violation(P, x.data()).max_bound, 0.2);
  // an obstacle where the placed object goes
  auto scene = hm.scene;
  scene.obstacles[1].pose.position = {hm.x[0] + 0.02, hm.x[1], 0.05};
  PickPlaceProblem P2(scene);
  std::set<std::string> fams;
  for (const auto& b : check_violation(P2, hm.x.data()).blocks)
    if (b.max_violation > 1e-6) fams.insert(b.family);
  EXPECT_TRUE(fams.count("object_place_clear"));
  EXPECT_TRUE(fams.count("collision_place"));
}

TEST(PickPlaceConstraints, JacobianMatchesCentralDifferencesAtRandomPoints) {
  const auto hm = test::hand_made_pick_place();
  for (const char* rows : {"per-body", "per-box"}) {
    PickPlaceOptions opt;
    opt.collision_rows = rows;
    PickPlaceProblem P(hm.scene, opt);
    PhiloxStream rng(21, 0);
    int entries = 0, kinks = 0;
    for (int trial = 0; trial < 40; ++trial) {
      const auto r = check_fd(P, test::random_pick_place_x(rng, hm.scene));
      EXPECT_LE(r.worst, 1e-5) << rows << ": " << r.worst_where;
      entries += r.entries;
      kinks += r.kinks;
    }
    EXPECT_LT(kinks, entries / 100) << rows << ": " << kinks << " of " << entries << " entries at a kink";
  }
}

TEST(PickPlaceConstraints, PerBoxRowsAreTheMinimumOfPerBodyRows) {
  const auto hm = test::hand_made_pick_place();
  PickPlaceOptions per_body, per_box;
  per_body.collision_rows = "per-body";
  per_box.collision_rows = "per-box";
  const PickPlaceProblem body(hm.scene, per_body), box(hm.scene, per_box);
  EXPECT_LT(box.num_constraints(), body.num_constraints() - 50);
  EXPECT_THROW(PickPlaceProblem(hm.scene, PickPlaceOptions{0.01, 0.008, 0.005, "per-link"}), Error);
  PhiloxStream rng(24, 0);
  for (int trial = 0; trial < 30; ++trial) {
    const auto x = test::random_pick_place_x(rng, hm.scene);
    std::vector<double> fb(body.num_constraints()), fx(box.num_constraints());
    body.evaluate(x.data(), fb.data(), nullptr);
    box.evaluate(x.data(), fx.data(), nullptr);
    // the per-box row of (configuration, box) is the largest violation margin - d over its bodies
    std::map<std::string, double> worst;
    for (const auto& b : body.blocks())
      if (b.family == "collision_pick" || b.family == "collision_place") {
        const std::string key = b.family + b.name.substr(b.name.find(','));
        worst[key] = worst.count(key) ? std::max(worst[key], fb[b.row]) : fb[b.row];
      }
    for (const auto& b : box.blocks())
      if (b.family == "collision_pick" || b.family == "collision_place") {
        const std::string key = b.family + b.name.substr(b.name.find(','));
        ASSERT_TRUE(worst.count(key)) << b.name;
        EXPECT_DOUBLE_EQ(fx[b.row], worst[key]) << b.name;
      }
    // the other blocks are the same
    EXPECT_EQ(check_violation(box, x.data()).max_equality, check_violation(body, x.data()).max_equality);
  }
  EXPECT_TRUE(check_violation(box, hm.x.data()).feasible(1e-9));
}

TEST(PickPlaceConstraints, JacobianMatchesCentralDifferencesNearContactAndLimits) {
  const auto hm = test::hand_made_pick_place();
  PickPlaceProblem P(hm.scene);
  PhiloxStream rng(22, 0);
  int entries = 0, kinks = 0;
  for (int trial = 0; trial < 40; ++trial) {
    // near the solution: the fingers at the object, the placed object on the table, spheres near
    // the table and the object; every other trial a joint within 1e-3 of its limit
    auto x = hm.x;
    for (auto& v : x) v += rng.uniform(-0.01, 0.01);
    if (trial % 2) {
      const int i = int(rng.below(7));
      x[14 + i] = panda::kJointLower[i] + 1e-3;
      x[21 + i] = panda::kJointUpper[i] - 1e-3;
    }
    const auto r = check_fd(P, x);
    EXPECT_LE(r.worst, 1e-5) << r.worst_where;
    entries += r.entries;
    kinks += r.kinks;
  }
  EXPECT_LT(kinks, entries / 100) << kinks << " of " << entries << " entries at a kink";
}

TEST(PickPlaceConstraints, FloatEvaluationAgreesWithDouble) {
  const auto hm = test::hand_made_pick_place();
  PickPlaceProblem P(hm.scene);
  PhiloxStream rng(23, 0);
  const int m = P.num_constraints(), nnz = P.jacobian_nnz();
  std::vector<double> f(m), J(nnz);
  std::vector<float> ff(m), Jf(nnz);
  long jac_off = 0, jac_total = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const auto x = test::random_pick_place_x(rng, hm.scene);
    std::vector<float> xf(x.begin(), x.end());
    P.evaluate(x.data(), f.data(), J.data());
    P.evaluate(xf.data(), ff.data(), Jf.data());
    // float32 FK over 7 joints: errors of a few 1e-6 m; the argmin sphere may differ between
    // the two when two spheres are within float rounding of each other, so compare values only
    // (a different argmin gives the same value to rounding); the Jacobian entry by entry below.
    for (int i = 0; i < m; ++i) ASSERT_NEAR(ff[i], f[i], 2e-5 * (1 + std::abs(f[i]))) << "row " << i;
    // Jacobians: float rounding through the chain is ~1e-6 relative; allow 1e-3 (1 + |J|) and
    // count the entries beyond (rows whose nearest sphere or face switched between precisions)
    for (int e = 0; e < nnz; ++e) jac_off += !(std::abs(Jf[e] - J[e]) <= 1e-3 * (1 + std::abs(J[e])));
    jac_total += nnz;
  }
  EXPECT_LE(jac_off, jac_total / 1000) << jac_off << " of " << jac_total << " float Jacobian entries differ";
}

TEST(PickPlaceConstraints, RefusesScenesItCannotModel) {
  auto hm = test::hand_made_pick_place();
  auto s = hm.scene;
  s.objects[0].size = {0.1, 0.09, 0.2};  // too wide on every axis
  EXPECT_THROW(PickPlaceProblem{s}, Error);
  s = hm.scene;
  s.task = "handover";
  EXPECT_THROW(PickPlaceProblem{s}, Error);
  s = hm.scene;
  s.goals.clear();
  EXPECT_THROW(PickPlaceProblem{s}, Error);
}
