// The block protocol's skip (block_sinks.h): a sink may return f = nullptr for a block and the
// task's template then computes and writes nothing of it. LaneSink uses this to deal the blocks
// of one evaluation to the lanes of a warp (kernels/src/projection_warp.cuh); here the lanes are
// emulated one after the other on the host. Checked for every task, in double and float, at random
// points in the bounds: the lanes together write every value of f and J exactly as one ArraySink
// evaluation does (bit for bit: each block is the same code on the same inputs), each lane counts
// the whole layout, and the recorded block table is the problem's. A template that computed a
// skipped block would write through a null pointer (a crash); one that skipped a block it was
// given would leave this test's NaN sentinels in place.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "dgcs/problem/block_sinks.h"
#include "dgcs/problem/with_task.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tasks.h"

using namespace dgcs;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// The reference: one ArraySink evaluation. Returns the sizes it wrote (rows, values).
template <class Eval, class T>
std::pair<int, int> evaluate_all(const typename Eval::template Params<T>& P, const std::vector<T>& x, std::vector<T>& f,
                                 std::vector<T>& J) {
  f.assign(4096, T(0));
  J.assign(1 << 16, T(0));
  blocks::ArraySink<T, typename Eval::Vars> sink{f.data(), J.data()};
  Eval::evaluate(P, x.data(), sink);
  f.resize(size_t(sink.row));
  J.resize(size_t(sink.nnz));
  return {sink.row, sink.nnz};
}

struct LaneResult {
  int blocks = 0;
  std::vector<int> brow, brows, bmask;
};

// The lanes' evaluations into one f and J filled with NaN first; every lane's counters checked.
template <class Eval, class T>
LaneResult evaluate_lanes(const typename Eval::template Params<T>& P, const std::vector<T>& x, int lanes, int m, int nnz,
                          int b_cap, bool jacobian, std::vector<T>& f, std::vector<T>& J, const std::string& what) {
  const T nan = std::numeric_limits<T>::quiet_NaN();
  f.assign(size_t(m), nan);
  J.assign(size_t(nnz), nan);
  LaneResult r;
  r.brow.assign(size_t(b_cap), -1);
  r.brows.assign(size_t(b_cap), -1);
  r.bmask.assign(size_t(b_cap), -1);
  for (int lane = 0; lane < lanes; ++lane) {
    blocks::LaneSink<T, typename Eval::Vars> sink{f.data(), jacobian ? J.data() : nullptr, r.brow.data(), r.brows.data(),
                                                  r.bmask.data(), m, nnz, b_cap, lane, lanes};
    Eval::evaluate(P, x.data(), sink);
    EXPECT_FALSE(sink.overflow) << what << " lane " << lane;
    EXPECT_EQ(sink.row, m) << what << " lane " << lane;
    EXPECT_EQ(sink.nnz, nnz) << what << " lane " << lane;
    if (lane == 0) r.blocks = sink.nb;
    EXPECT_EQ(sink.nb, r.blocks) << what << " lane " << lane;
  }
  return r;
}

template <class Eval, class T>
void check_task(const TaskProblem<Eval>& problem, const typename Eval::template Params<T>& P, std::mt19937_64& rng,
                const std::string& what) {
  const Problem& prob = problem;
  const int n = prob.num_variables();
  for (int point = 0; point < 3; ++point) {
    std::vector<T> x(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) {
      std::uniform_real_distribution<double> u(prob.lower()[size_t(k)], prob.upper()[size_t(k)]);
      x[size_t(k)] = T(u(rng));
    }
    std::vector<T> f_ref, J_ref;
    const auto [m, nnz] = evaluate_all<Eval, T>(P, x, f_ref, J_ref);
    const int B = int(prob.blocks().size());
    for (int lanes : {1, 2, 7, 32, 200}) {
      for (bool jacobian : {true, false}) {
        const std::string w = what + " point " + std::to_string(point) + ", " + std::to_string(lanes) + " lanes" +
                              (jacobian ? "" : ", values only");
        std::vector<T> f, J;
        const LaneResult r = evaluate_lanes<Eval, T>(P, x, lanes, m, nnz, B, jacobian, f, J, w);
        ASSERT_EQ(r.blocks, B) << w;
        int differ = 0;
        for (int i = 0; i < m; ++i) differ += !same_bits(f[size_t(i)], f_ref[size_t(i)]);
        EXPECT_EQ(differ, 0) << w << ": rows of f unlike the ArraySink's (or never written)";
        if (jacobian) {
          differ = 0;
          for (int i = 0; i < nnz; ++i) differ += !same_bits(J[size_t(i)], J_ref[size_t(i)]);
          EXPECT_EQ(differ, 0) << w << ": Jacobian values unlike the ArraySink's (or never written)";
        }
        for (int b = 0; b < B; ++b) {
          const BlockInfo& info = prob.blocks()[size_t(b)];
          int mask = 0;
          for (int v : info.vars) mask |= 1 << v;
          EXPECT_EQ(r.brow[size_t(b)], info.row) << w << " block " << info.name;
          EXPECT_EQ(r.brows[size_t(b)], info.rows) << w << " block " << info.name;
          EXPECT_EQ(r.bmask[size_t(b)], mask) << w << " block " << info.name;
        }
      }
    }
  }
}

class LaneSinkTasks : public ::testing::TestWithParam<std::string> {};

TEST_P(LaneSinkTasks, LanesTogetherWriteWhatOneEvaluationWrites) {
  const TaskSpec& task = task_spec(GetParam());
  std::mt19937_64 rng(4242);
  int checked = 0;
  for (std::uint64_t seed = 0; seed < 3; ++seed) {
    const auto problem = task.make_problem(task.sample_scene(seed));
    const std::string what = GetParam() + " scene " + std::to_string(seed);
    ASSERT_TRUE(with_task(*problem, [&](const auto& tp) {
      using TP = std::decay_t<decltype(tp)>;
      using Eval = typename TP::Task;
      check_task<Eval, double>(tp, tp.params(), rng, what + " double");
      check_task<Eval, float>(tp, tp.params_float(), rng, what + " float");
      ++checked;
    })) << what << ": not a TaskProblem";
  }
  EXPECT_EQ(checked, 3);
}

INSTANTIATE_TEST_SUITE_P(Tasks, LaneSinkTasks, ::testing::Values("pick-place", "handover", "assembly"));

// Pick-and-Place's other collision layout (one row per box: the nearest sphere of all bodies),
// whose block starts before its bodies are searched.
TEST(LaneSink, PickPlacePerBoxCollisionRowsToo) {
  const TaskSpec& task = task_spec("pick-place");
  const auto problem = task.make_problem(task.sample_scene(1));
  std::mt19937_64 rng(77);
  ASSERT_TRUE(with_task(*problem, [&](const auto& tp) {
    using TP = std::decay_t<decltype(tp)>;
    using Eval = typename TP::Task;
    if constexpr (std::is_same_v<Eval, pick_place::Eval>) {
      auto P = tp.params();
      P.collision_per_box = 1 - P.collision_per_box;
      std::vector<double> x(size_t(problem->num_variables()));
      for (size_t k = 0; k < x.size(); ++k)
        x[k] = std::uniform_real_distribution<double>(problem->lower()[k], problem->upper()[k])(rng);
      std::vector<double> f_ref, J_ref, f, J;
      const auto [m, nnz] = evaluate_all<Eval, double>(P, x, f_ref, J_ref);
      EXPECT_NE(m, problem->num_constraints()) << "the other layout should have another number of rows";
      const LaneResult r = evaluate_lanes<Eval, double>(P, x, 32, m, nnz, 512, true, f, J, "per-box");
      EXPECT_GT(r.blocks, 0);
      int differ = 0;
      for (int i = 0; i < m; ++i) differ += !same_bits(f[size_t(i)], f_ref[size_t(i)]);
      for (int i = 0; i < nnz; ++i) differ += !same_bits(J[size_t(i)], J_ref[size_t(i)]);
      EXPECT_EQ(differ, 0);
    } else {
      ADD_FAILURE() << "pick-place is not pick_place::Eval";
    }
  }));
}

// Capacities smaller than the evaluation: overflow is reported, nothing is written past them.
TEST(LaneSink, OverflowIsReportedAndNothingIsWrittenPastTheCapacities) {
  const TaskSpec& task = task_spec("handover");
  const auto problem = task.make_problem(task.sample_scene(0));
  const int m = problem->num_constraints(), nnz = problem->jacobian_nnz(), B = int(problem->blocks().size());
  std::vector<double> x(size_t(problem->num_variables()));
  for (size_t k = 0; k < x.size(); ++k) x[k] = 0.5 * (problem->lower()[k] + problem->upper()[k]);
  const double guard = -12345.0;
  ASSERT_TRUE(with_task(*problem, [&](const auto& tp) {
    using TP = std::decay_t<decltype(tp)>;
    using Eval = typename TP::Task;
    // the buffers are one larger than the capacities; the extra entry must keep its guard value
    std::vector<double> f(size_t(m / 2) + 1, guard), J(size_t(nnz / 2) + 1, guard);
    std::vector<int> brow(size_t(B / 2) + 1, -7), brows(brow), bmask(brow);
    for (int lane = 0; lane < 4; ++lane) {
      blocks::LaneSink<double, typename Eval::Vars> sink{f.data(), J.data(), brow.data(), brows.data(), bmask.data(),
                                                         m / 2, nnz / 2, B / 2, lane, 4};
      Eval::evaluate(tp.params(), x.data(), sink);
      EXPECT_TRUE(sink.overflow) << "lane " << lane;
      EXPECT_EQ(sink.row, m) << "it still counts the whole evaluation";
    }
    EXPECT_EQ(f.back(), guard);
    EXPECT_EQ(J.back(), guard);
    EXPECT_EQ(brow.back(), -7);
  }));
}

}  // namespace
