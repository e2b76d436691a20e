// Projections on threads (pool.h: project_all_threads) and the per-thread getrusage library.
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "dgcs/error.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/projector.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/pick_place_task.h"
#include "fixtures.h"

using namespace dgcs;

TEST(ProjectionThreads, IdenticalToSerialWithTheDenseSolver) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  auto seeds = rand_seeds(P, 7, 24);
  ProjectionOptions opt;
  opt.time_budget_ms = 0;
  opt.max_iter = 60;
  const auto a = project_all(P, seeds, 0, opt);
  const auto b = project_all_threads(P, seeds, opt, 3);
  ASSERT_EQ(a.size(), b.size());
  int feasible = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x, b[i].x) << "seed " << i;
    EXPECT_EQ(a[i].status, b[i].status) << "seed " << i;
    EXPECT_EQ(a[i].iterations, b[i].iterations) << "seed " << i;
    feasible += b[i].feasible;
  }
  EXPECT_GT(feasible, 0);
}

TEST(ProjectionThreads, RefusesASolverThatIsNotThreadSafe) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  ProjectionOptions opt;
  opt.linear_solver = "mumps";
  EXPECT_THROW(project_all_threads(P, {hm.x}, opt, 2), Error);
}

TEST(ProjectionThreads, RusageLibraryAnswersForTheCallingThread) {
  const std::string lib = DGCS_RUSAGE_THREAD_LIB;
  void* h = dlopen(lib.c_str(), RTLD_NOW | RTLD_LOCAL);
  ASSERT_NE(h, nullptr) << dlerror();
  using Fn = int (*)(int, struct rusage*);
  const auto per_thread = reinterpret_cast<Fn>(dlsym(h, "getrusage"));
  ASSERT_NE(per_thread, nullptr);
  // another thread burns ~300 ms of CPU; this thread sleeps: its own CPU time stays small, the
  // process's grows
  std::atomic<bool> stop{false};
  std::thread burner([&] {
    volatile double s = 0;
    while (!stop) s = s + 1.0;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  stop = true;
  burner.join();
  struct rusage mine {}, all {};
  ASSERT_EQ(per_thread(RUSAGE_SELF, &mine), 0);
  ASSERT_EQ(getrusage(RUSAGE_SELF, &all), 0);
  const double mine_s = mine.ru_utime.tv_sec + mine.ru_utime.tv_usec * 1e-6;
  const double all_s = all.ru_utime.tv_sec + all.ru_utime.tv_usec * 1e-6;
  EXPECT_LT(mine_s + 0.05, all_s) << "per thread " << mine_s << " s, process " << all_s << " s";
  dlclose(h);
}
