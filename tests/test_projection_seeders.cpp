// The Rand and Rand Data seeders (seeders.h) and reading solutions back from .npz / .json.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <cstdint>
#include <filesystem>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/solutions_file.h"
#include "dgcs/math/philox.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/pick_place_task.h"
#include "fixtures.h"

using namespace dgcs;

namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("dgcs_seeders_" + std::to_string(::getpid()) + "_" + name)).string();
}

TEST(ProjectionSeeders, RandIsDeterministicBoundedAndUnitQuaternions) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  const auto a = rand_seeds(P, 9, 50);
  const auto b = rand_seeds(P, 9, 10);
  ASSERT_EQ(a.size(), 50u);
  for (size_t i = 0; i < b.size(); ++i) EXPECT_EQ(a[i], b[i]);  // seed i depends on i only
  EXPECT_NE(a[0], rand_seeds(P, 10, 1)[0]);
  for (const auto& x : a) {
    ASSERT_EQ(x.size(), 28u);
    for (int k = 0; k < 28; ++k) {
      EXPECT_GE(x[k], P.lower()[k]);
      EXPECT_LE(x[k], P.upper()[k]);
    }
    for (int off : {3, 10}) {
      double s = 0;
      for (int c = 0; c < 4; ++c) s += x[off + c] * x[off + c];
      EXPECT_NEAR(s, 1.0, 1e-12);
    }
  }
  // zero spread gives the reference
  RandSeederOptions zero{0, 0, 0};
  const auto z = rand_seeds(P, 1, 1, zero)[0];
  const auto ref = pick_place_reference(P);
  for (int k = 0; k < 28; ++k) EXPECT_NEAR(z[k], ref[k], 1e-15) << k;
}

TEST(ProjectionSeeders, RandMixReplacesAnEvenlySpreadShareFromRandsOwnStreams) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  const auto ref = pick_place_reference(P);
  // the positions: 0.5 alternates (the first the generator's), 0.25 every fourth, 0 none, 1 all
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(is_rand_in_mix(i, 0.5), i % 2 == 1) << i;
    EXPECT_EQ(is_rand_in_mix(i, 0.25), i % 4 == 3) << i;
    EXPECT_FALSE(is_rand_in_mix(i, 0.0)) << i;
    EXPECT_TRUE(is_rand_in_mix(i, 1.0)) << i;
  }
  int picked = 0;
  for (int i = 0; i < 1000; ++i) picked += is_rand_in_mix(i, 0.3);
  EXPECT_EQ(picked, 300);
  // a stand-in for a generator's seeds: all-0.5 rows; mixed, the picked rows are Rand seed i of the same stream
  const std::vector<std::vector<double>> model(7, std::vector<double>(28, 0.5));
  const auto rand = rand_seeds(P, ref, 11, 7);
  auto mixed = model;
  mix_in_rand_seeds(P, ref, 11, 0.5, mixed);
  for (size_t i = 0; i < mixed.size(); ++i) EXPECT_EQ(mixed[i], i % 2 ? rand[i] : model[i]) << i;
  mixed = model;
  mix_in_rand_seeds(P, ref, 11, 1.0, mixed);
  EXPECT_EQ(mixed, rand);
  mixed = model;
  mix_in_rand_seeds(P, ref, 11, 0.0, mixed);
  EXPECT_EQ(mixed, model);
  for (double bad : {-0.1, 1.5, std::nan("")}) EXPECT_THROW(mix_in_rand_seeds(P, ref, 11, bad, mixed), Error) << bad;
  EXPECT_EQ(mixed, model);  // a refused share changes nothing
}

TEST(ProjectionSeeders, ReferenceIsUprightAtTheGoalWithATopGrasp) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  const auto x = pick_place_reference(P);
  const auto rep = check_violation(P, x.data());
  for (const auto& b : rep.blocks)
    if (b.family == "p_quat_norm" || b.family == "t_quat_norm" || b.family == "place_upright" ||
        b.family == "place_height" || b.family == "place_in_goal" || b.family == "grasp_axis" ||
        b.family == "grasp_center") {
      EXPECT_LE(b.max_violation, 1e-12) << b.name;
    }
}

// seed_violation_sq: zero at an exact solution, quadratic in a small step off it (the equality
// rows dominate: doubling the step quadruples it), bound excursions counted.
TEST(ProjectionSeeders, SeedViolationIsTheSquaredScaledViolation) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  EXPECT_LT(seed_violation_sq(P, hm.x), 1e-12);
  std::vector<double> d(hm.x.size());
  PhiloxStream rng(5, 0);
  for (auto& v : d) v = rng.normal();
  auto at = [&](double e) {
    std::vector<double> x = hm.x;
    for (std::size_t k = 0; k < x.size(); ++k) x[k] += e * d[k] * (P.upper()[k] - P.lower()[k]) * 1e-3;
    return seed_violation_sq(P, x);
  };
  const double s1 = at(1e-2), s2 = at(2e-2);
  EXPECT_GT(s1, 0.0);
  EXPECT_NEAR(s2 / s1, 4.0, 0.05) << s1 << " " << s2;
  std::vector<double> out = hm.x;
  out[14] = P.upper()[14] + 0.5;  // q1's first joint past its limit
  EXPECT_GE(seed_violation_sq(P, out), 0.25);
  out[14] = std::nan("");
  EXPECT_TRUE(std::isinf(seed_violation_sq(P, out)));
  out = hm.x;
  out[0] = std::numeric_limits<double>::infinity();  // p's x: a position outside every bound
  EXPECT_TRUE(std::isinf(seed_violation_sq(P, out)));
  EXPECT_THROW(seed_violation_sq(P, std::vector<double>(3, 0.0)), Error);
}

// rank_seeds: by violation, a near-duplicate of a taken seed pushed behind the others.
TEST(ProjectionSeeders, RankSeedsOrdersByViolationAndSkipsNearDuplicates) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  std::vector<double> dup = hm.x, mid = hm.x, bad = hm.x;
  dup[14] += 1e-4;
  mid[14] += 0.3, mid[15] -= 0.3;
  for (int k = 14; k < 28; ++k) bad[std::size_t(k)] += 0.8 * ((k % 2) ? 1 : -1);
  const std::vector<std::vector<double>> c = {bad, mid, hm.x, dup};
  ASSERT_LT(seed_violation_sq(P, dup), seed_violation_sq(P, mid));
  ASSERT_LT(seed_violation_sq(P, mid), seed_violation_sq(P, bad));
  EXPECT_EQ(rank_seeds(P, c, 3, 0.01), (std::vector<std::vector<double>>{hm.x, mid, bad}));
  EXPECT_EQ(rank_seeds(P, c, 4, 0.01), (std::vector<std::vector<double>>{hm.x, mid, bad, dup}));
  EXPECT_EQ(rank_seeds(P, c, 3, 0.0), (std::vector<std::vector<double>>{hm.x, dup, mid}));
  EXPECT_EQ(rank_seeds(P, c, 9, 0.0).size(), 4u);
  EXPECT_TRUE(rank_seeds(P, c, 0, 0.0).empty());
  EXPECT_THROW(rank_seeds(P, c, -1, 0.0), Error);
  EXPECT_THROW(rank_seeds(P, c, 1, -0.1), Error);
  EXPECT_THROW(rank_seeds(P, {std::vector<double>(3, 0.0)}, 1, 0.0), Error);
}

TEST(ProjectionSeeders, RandDataDrawsRowsOfTheSet) {
  const std::vector<std::vector<double>> sols = {{1, 2}, {3, 4}, {5, 6}};
  const auto s = rand_data_seeds(sols, 2, 3, 100);
  int count[3] = {0, 0, 0};
  for (const auto& x : s) {
    bool found = false;
    for (int r = 0; r < 3; ++r)
      if (x == sols[size_t(r)]) { ++count[r]; found = true; }
    EXPECT_TRUE(found);
  }
  for (int c : count) EXPECT_GT(c, 10);
  EXPECT_THROW(rand_data_seeds({}, 2, 3, 1), Error);
  EXPECT_THROW(rand_data_seeds({{1, 2, 3}}, 2, 3, 1), Error);
}

TEST(ProjectionSeeders, LoadSolutionsFromNpzKeepsFeasibleRows) {
  const std::vector<double> x = {1, 2, 3, 4, 5, 6};
  const std::vector<std::uint8_t> feasible = {1, 0, 1};
  const std::string path = temp_path("s.npz");
  save_npz(path, {{"x", NpyDtype::kFloat64, {3, 2}, x.data()}, {"feasible", NpyDtype::kUInt8, {3}, feasible.data()}});
  const auto rows = load_solutions(path);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0], (std::vector<double>{1, 2}));
  EXPECT_EQ(rows[1], (std::vector<double>{5, 6}));
  const std::vector<std::uint8_t> none = {0, 0, 0};
  save_npz(path, {{"x", NpyDtype::kFloat64, {3, 2}, x.data()}, {"feasible", NpyDtype::kUInt8, {3}, none.data()}});
  EXPECT_THROW(load_solutions(path), Error);
  save_npz(path, {{"y", NpyDtype::kFloat64, {3, 2}, x.data()}});
  EXPECT_THROW(load_solutions(path), Error);
  write_file_atomic(path, "not a zip at all, certainly not");
  EXPECT_THROW(load_solutions(path), Error);
  std::filesystem::remove(path);
}

TEST(ProjectionSeeders, LoadSolutionsFromJson) {
  const std::string path = temp_path("s.json");
  write_file_atomic(path, "[[1, 2], [3, 4.5]]");
  const auto rows = load_solutions(path);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1][1], 4.5);
  write_file_atomic(path, "[[1, \"a\"]]");
  EXPECT_THROW(load_solutions(path), Error);
  write_file_atomic(path, "{");
  EXPECT_THROW(load_solutions(path), Error);
  std::filesystem::remove(path);
}

}  // namespace
