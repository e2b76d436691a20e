// What every task behind TaskSpec (scenes/include/dgcs/scenes/task.h) must do, checked for each
// implemented task the same way: deterministic scenes that survive the JSON round trip and the
// scene loader's rules, a problem whose layout is consistent (contiguous variables, bounds, a
// sampling order that names every variable once with parents before children), a Rand reference
// inside the bounds with unit quaternions, mode codes that are in range and labelled, mode seeds
// that are deterministic functions of their stream, tau masks for the objects, and a picture.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>

#include "dgcs/error.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/scene_picture.h"
#include "dgcs/scenes/solution_picture.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tasks.h"
#include "dgcs/scenes/tau.h"

using namespace dgcs;

namespace {

std::vector<std::string> implemented_tasks() {
  std::vector<std::string> out;
  for (const auto& t : known_tasks()) {
    try {
      task_spec(t);
      out.push_back(t);
    } catch (const Error&) {
    }
  }
  return out;
}

void expect_unit_quaternions(const Problem& P, const std::vector<double>& x, const std::string& what) {
  for (const auto& v : P.variables())
    if (v.kind == "pose_wxyz") {
      double s = 0;
      for (int c = 3; c < 7; ++c) s += x[size_t(v.offset + c)] * x[size_t(v.offset + c)];
      EXPECT_NEAR(s, 1.0, 1e-9) << what << ": " << v.name;
    }
}

void expect_within_bounds(const Problem& P, const std::vector<double>& x, const std::string& what) {
  ASSERT_EQ(int(x.size()), P.num_variables()) << what;
  for (int k = 0; k < P.num_variables(); ++k) {
    EXPECT_TRUE(std::isfinite(x[size_t(k)])) << what << " [" << k << "]";
    EXPECT_GE(x[size_t(k)], P.lower()[size_t(k)]) << what << " [" << k << "]";
    EXPECT_LE(x[size_t(k)], P.upper()[size_t(k)]) << what << " [" << k << "]";
  }
}

TEST(TaskRegistry, EveryKnownTaskIsImplemented) {
  EXPECT_EQ(implemented_tasks(), known_tasks());
}

TEST(TaskRegistry, UnknownTaskNamesTheKnownOnes) {
  try {
    task_spec("stacking");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown task 'stacking' (known tasks: pick-place, assembly, handover)"),
              std::string::npos)
        << e.what();
  }
}

class TaskContract : public ::testing::TestWithParam<std::string> {};

TEST_P(TaskContract, ScenesAreDeterministicAndRoundTrip) {
  const TaskSpec& task = task_spec(GetParam());
  EXPECT_EQ(task.name(), GetParam());
  for (std::uint64_t seed : {0ull, 1ull, 77ull, 123456789ull}) {
    const Scene a = task.sample_scene(seed), b = task.sample_scene(seed);
    const std::string ja = scene_to_json(a);
    EXPECT_EQ(ja, scene_to_json(b)) << "seed " << seed;
    EXPECT_EQ(a.task, GetParam());
    EXPECT_EQ(a.seed, seed);
    EXPECT_GE(a.obstacles.size(), 3u);
    EXPECT_LE(a.obstacles.size(), 5u);
    const Scene back = parse_scene_json(ja);  // passes the loader's task rules
    EXPECT_EQ(scene_to_json(back), ja);
  }
  EXPECT_NE(scene_to_json(task.sample_scene(1)), scene_to_json(task.sample_scene(2)));
}

TEST_P(TaskContract, ProblemLayoutIsConsistent) {
  const TaskSpec& task = task_spec(GetParam());
  for (std::uint64_t seed = 0; seed < 4; ++seed) {
    const auto P = task.make_problem(task.sample_scene(seed));
    EXPECT_EQ(P->task(), GetParam());
    int next = 0;
    std::set<std::string> names;
    for (const auto& v : P->variables()) {
      EXPECT_EQ(v.offset, next) << v.name;
      next += v.size;
      EXPECT_TRUE(names.insert(v.name).second) << "duplicate variable " << v.name;
      EXPECT_TRUE(v.kind == "pose_wxyz" || v.kind == "joints" || v.kind == "base_se2") << v.kind;
      EXPECT_EQ(v.size, v.kind == "base_se2" ? 3 : 7) << v.name;
      EXPECT_FALSE(v.meaning.empty()) << v.name;
    }
    EXPECT_EQ(next, P->num_variables());
    for (int k = 0; k < P->num_variables(); ++k) EXPECT_LT(P->lower()[size_t(k)], P->upper()[size_t(k)]) << k;
    // the sampling order: every variable once, parents sampled before
    std::set<std::string> seen;
    for (const auto& f : P->sampling_order()) {
      EXPECT_TRUE(names.count(f.variable)) << f.variable;
      for (const auto& p : f.parents) EXPECT_TRUE(seen.count(p)) << f.variable << " | " << p;
      EXPECT_TRUE(seen.insert(f.variable).second) << f.variable;
    }
    EXPECT_EQ(seen, names);
    // every block can be checked when its last-sampled variable is drawn: its variables are that
    // variable and its parents (paper 5.1: each factor learns from the constraints it completes)
    std::map<std::string, int> order;
    for (size_t i = 0; i < P->sampling_order().size(); ++i) order[P->sampling_order()[i].variable] = int(i);
    for (const auto& b : P->blocks()) {
      std::string last;
      for (int v : b.vars) {
        const std::string& n = P->variables()[size_t(v)].name;
        if (last.empty() || order[n] > order[last]) last = n;
      }
      const auto& f = P->sampling_order()[size_t(order[last])];
      for (int v : b.vars) {
        const std::string& n = P->variables()[size_t(v)].name;
        EXPECT_TRUE(n == last || std::find(f.parents.begin(), f.parents.end(), n) != f.parents.end())
            << GetParam() << ": block " << b.name << " needs " << n << ", not a parent of " << last;
      }
    }
    // rows and Jacobian sizes agree with the blocks
    int rows = 0, nnz = 0;
    for (const auto& b : P->blocks()) {
      EXPECT_EQ(b.row, rows) << b.name;
      rows += b.rows;
      nnz += b.rows * b.cols;
    }
    EXPECT_EQ(rows, P->num_constraints());
    EXPECT_EQ(nnz, P->jacobian_nnz());
  }
}

TEST_P(TaskContract, ReferencePointIsInsideTheBoundsWithUnitQuaternions) {
  const TaskSpec& task = task_spec(GetParam());
  const auto P = task.make_problem(task.sample_scene(5));
  const auto ref = task.reference_point(*P);
  expect_within_bounds(*P, ref, "reference");
  expect_unit_quaternions(*P, ref, "reference");
  for (const auto& x : rand_seeds(*P, ref, 3, 8)) {
    expect_within_bounds(*P, x, "rand seed");
    expect_unit_quaternions(*P, x, "rand seed");
  }
}

TEST_P(TaskContract, ModeSeedsAreDeterministicAndLabelled) {
  const TaskSpec& task = task_spec(GetParam());
  const auto P = task.make_problem(task.sample_scene(9));
  const auto modes = task.modes(*P);
  ASSERT_FALSE(modes.empty());
  std::set<std::string> labels;
  for (int c = 0; c < task.num_mode_codes(); ++c) EXPECT_TRUE(labels.insert(task.mode_label(c)).second) << c;
  EXPECT_EQ(task.mode_label(task.num_mode_codes()).rfind("unknown", 0), 0u);
  for (size_t i = 0; i < modes.size() && i < 6; ++i) {
    const int m = modes[i];
    EXPECT_GE(m, 0);
    EXPECT_LT(m, task.num_mode_codes());
    PhiloxStream r1(42, i), r2(42, i);
    const auto a = task.mode_seed(*P, m, r1), b = task.mode_seed(*P, m, r2);
    EXPECT_EQ(a, b) << task.mode_label(m);
    expect_within_bounds(*P, a, task.mode_label(m));
    const int c = task.classify_mode(*P, a.data());
    EXPECT_GE(c, 0);
    EXPECT_LT(c, task.num_mode_codes());
  }
}

TEST_P(TaskContract, TauShowsTheObjectsAndThePictureDraws) {
  const TaskSpec& task = task_spec(GetParam());
  const Scene s = task.sample_scene(11);
  const Tau tau = render_tau(s);
  auto mask_sum = [&](int c) {
    double sum = 0;
    for (int i = 0; i < Tau::kHeight; ++i)
      for (int j = 0; j < Tau::kWidth; ++j) sum += tau.at(c, i, j);
    return sum;
  };
  EXPECT_GT(mask_sum(Tau::kObjectMask), 0) << "channel 1: the (first) object";
  EXPECT_GT(mask_sum(Tau::kGoalMask), 0) << "channel 2: the goal region, or assembly's second object";
  EXPECT_GT(mask_sum(Tau::kObstacleMask), 0);
  const auto P = task.make_problem(s);
  ScenePicture picture(s);
  const auto before = picture.rgb();
  PhiloxStream rng(1, 0);
  const auto x = task.mode_seed(*P, task.modes(*P)[0], rng);
  task.draw_solution(picture, *P, x.data(), solution_color(0));
  EXPECT_NE(picture.rgb(), before) << "draw_solution drew nothing";
}

INSTANTIATE_TEST_SUITE_P(Tasks, TaskContract, ::testing::ValuesIn(implemented_tasks()),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& c : n)
                             if (c == '-') c = '_';
                           return n;
                         });

}  // namespace
