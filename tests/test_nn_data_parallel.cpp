// Data-parallel training (dgcs/nn/data_parallel.h, issue 16) on the CPU: N replicas, one thread
// and one CPU backend each, averaging through ThreadReducerGroup, against one run of the summed
// batch. What multi-GPU training does with NCCL (tests/gpu/test_gpu_data_parallel.cpp runs it on
// the GPUs there are); here the arithmetic of the split is checked where every machine can run it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <exception>
#include <string>
#include <thread>
#include <vector>

#include "dgcs/cpu/nn_backend.h"
#include "dgcs/nn/data_parallel.h"
#include "dgcs/nn/gan_trainer.h"
#include "nn_toy_circles.h"

namespace {

using namespace dgcs::nn;
using namespace dgcs_test_toy;

struct Params {
  std::vector<float> g, d;    // parameters after the last step
  std::vector<float> gg, dg;  // the gradients of its generator and last critic update (averaged)
  std::vector<GanStepLog> logs;
};

Params read_out(const GanTrainer& t, std::vector<GanStepLog> logs) {
  Params p;
  p.g = t.generator_params();
  p.d = t.critic_params();
  p.gg = to_host(t.generator().grads);
  p.dg = to_host(t.critic().grads);
  p.logs = std::move(logs);
  return p;
}

struct ToySetup {
  Toy toy = make_toy(6, 8, 3);
  CirclePhi phi{toy.circles};
  GanModel model = toy_model();
  GanTrainConfig cfg;
  ToySetup() {
    cfg = toy_config();
    cfg.batch = 12;
    cfg.critic_steps = 2;
  }
};

Params run_single(const ToySetup& s, int steps) {
  dgcs::cpu::CpuNnBackend be;
  GanTrainer t(s.model, s.cfg, be, s.toy.data, &s.phi);
  std::vector<GanStepLog> logs;
  for (int i = 0; i < steps; ++i) logs.push_back(t.step());
  return read_out(t, logs);
}

// `world` replicas in threads; reducer(r) gives replica r's reducer (nullptr: none, the control).
template <class ReducerOf>
std::vector<Params> run_replicas(const ToySetup& s, int world, int steps, ReducerOf reducer, ThreadReducerGroup* group) {
  std::vector<Params> out(static_cast<std::size_t>(world));
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(world));
  std::vector<std::thread> threads;
  for (int r = 0; r < world; ++r)
    threads.emplace_back([&, r] {
      try {
        dgcs::cpu::CpuNnBackend be;
        GanTrainer t(s.model, s.cfg, be, s.toy.data, &s.phi, reducer(r));
        std::vector<GanStepLog> logs;
        for (int i = 0; i < steps; ++i) logs.push_back(t.step());
        out[std::size_t(r)] = read_out(t, logs);
      } catch (...) {
        errors[std::size_t(r)] = std::current_exception();
        if (group) group->abort();
      }
    });
  for (std::thread& t : threads) t.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

double max_abs_diff(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  double m = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) m = std::max(m, double(std::fabs(a[i] - b[i])));
  return m;
}
// max |a - b| / max |b|
double rel_diff(const std::vector<float>& a, const std::vector<float>& b) {
  double scale = 0;
  for (float v : b) scale = std::max(scale, double(std::fabs(v)));
  return max_abs_diff(a, b) / std::max(scale, 1e-30);
}

TEST(DataParallel, ThreadReducerAveragesInRankOrderWithTheSameBitsEverywhere) {
  const int world = 3;
  ThreadReducerGroup group(world);
  std::vector<std::vector<float>> bufs = {{1.f, 2.f, 0.1f}, {4.f, -2.f, 0.2f}, {7.f, 3.f, 0.3f}};
  std::vector<std::thread> threads;
  for (int r = 0; r < world; ++r)
    threads.emplace_back([&, r] {
      for (int rep = 0; rep < 2; ++rep) group.reducer(r).mean(bufs[std::size_t(r)].data(), 3, {});  // twice: the barrier is reusable
    });
  for (std::thread& t : threads) t.join();
  const float third = ((0.1f + 0.2f) + 0.3f) / 3.f;
  const std::vector<float> want = {4.f, 1.f, ((third + third) + third) / 3.f};
  for (int r = 0; r < world; ++r) EXPECT_EQ(bufs[std::size_t(r)], want) << "replica " << r;
  EXPECT_EQ(group.reducer(2).rank(), 2);
  EXPECT_EQ(group.reducer(0).world(), 3);
  EXPECT_THROW(group.reducer(3), dgcs::Error);
  EXPECT_THROW(ThreadReducerGroup(0), dgcs::Error);
}

TEST(DataParallel, AnAbortedGroupReleasesTheWaitingReplicas) {
  ThreadReducerGroup group(2);
  std::vector<float> buf(4, 1.f);
  bool threw = false;
  std::thread waiting([&] {
    try {
      group.reducer(0).mean(buf.data(), 4, {});  // replica 1 never comes
    } catch (const dgcs::Error&) {
      threw = true;
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  group.abort();
  waiting.join();
  EXPECT_TRUE(threw);
  EXPECT_THROW(group.reducer(1).mean(buf.data(), 4, {}), dgcs::Error) << "an aborted group refuses at once";
}

TEST(DataParallel, ARowSliceIsTheWholeBatchsSlice) {
  // replica r draws picks r b .. (r + 1) b - 1 of the whole batch's stream
  dgcs::cpu::CpuNnBackend be;
  ToySetup s;
  const DeviceDataset data = upload_dataset(be, s.model, s.toy.data);
  std::vector<int> whole(12), part(5), inst(12);
  be.draw_rows(data, 9, {3, nullptr}, 4, 0, 12, whole.data(), inst.data(), nullptr, nullptr, {});
  be.draw_rows(data, 9, {3, nullptr}, 4, 7, 5, part.data(), inst.data(), nullptr, nullptr, {});
  EXPECT_EQ(part, std::vector<int>(whole.begin() + 7, whole.end()));
  std::vector<float> u(12), v(5);
  be.draw_uniform(9, {3, nullptr}, 5, 0, 12, u.data(), {});
  be.draw_uniform(9, {3, nullptr}, 5, 7, 5, v.data(), {});
  EXPECT_EQ(v, std::vector<float>(u.begin() + 7, u.end()));
}

// The test of issue 16 on the CPU: 2 and 3 replicas of batch 12 / N against one run of batch 12.
// (1) The averaged gradients of a step equal the whole batch's up to the order of the batch sums:
//     float rounding of sums of 12 rows, < 1e-5 of the largest component (measured ~1e-7).
// (2) Over 4 steps the generator's parameters stay within 1e-5 (measured ~6e-8) and the losses
//     within 1e-2. The critic's parameters are not compared element by element: the gradient of its
//     output bias is exactly 0 (the WGAN loss and the penalty do not depend on it) and that of a
//     few last-layer weights nearly so, and Adam scales such rounding noise to +-lr a step (the
//     bias drifted 5e-3 after 3 steps at 3 replicas); its gradients are compared in (1).
// The control (replicas that do not average: each trains alone on its slice) must fail (1).
TEST(DataParallel, ReplicasEqualOneRunOfTheSummedBatch) {
  ToySetup s;
  s.cfg.critic_steps = 1;  // (1): the step's critic gradient is taken at the initial parameters
  const Params single1 = run_single(s, 1);
  const ToySetup s4;
  const int steps = 4;
  const Params single4 = run_single(s4, steps);
  for (int world : {2, 3}) {
    ThreadReducerGroup group(world);
    const auto averaged = [&](int r) { return Replica{&group.reducer(r)}; };
    const std::vector<Params> one = run_replicas(s, world, 1, averaged, &group);
    const double cg = rel_diff(one[0].dg, single1.dg), gg = rel_diff(one[0].gg, single1.gg);
    std::printf("world %d, one step: critic gradient %.3g, generator gradient %.3g (max |diff| / max |g|)\n", world, cg, gg);
    EXPECT_LT(cg, 1e-5) << "world " << world;
    EXPECT_LT(gg, 1e-5) << "world " << world;
    const std::vector<Params> reps = run_replicas(s4, world, steps, averaged, &group);
    for (int r = 1; r < world; ++r) {
      EXPECT_EQ(reps[std::size_t(r)].g, reps[0].g) << "replicas must hold the same bits, world " << world;
      EXPECT_EQ(reps[std::size_t(r)].d, reps[0].d) << "replicas must hold the same bits, world " << world;
    }
    const double dg = max_abs_diff(reps[0].g, single4.g);
    std::printf("world %d, %d steps: max |generator param - one run's| %.3g\n", world, steps, dg);
    EXPECT_LT(dg, 1e-5) << "world " << world;
    for (int i = 0; i < steps; ++i) {
      EXPECT_NEAR(reps[0].logs[std::size_t(i)].critic.loss, single4.logs[std::size_t(i)].critic.loss, 1e-2) << "step " << i;
      EXPECT_NEAR(reps[0].logs[std::size_t(i)].gen_loss, single4.logs[std::size_t(i)].gen_loss, 1e-2) << "step " << i;
      EXPECT_EQ(reps[0].logs[std::size_t(i)].iteration, i + 1);
    }
  }
  // control: the same slices without the averaging (a reducer that does nothing)
  struct Alone final : GradientReducer {
    int r;
    explicit Alone(int rank) : r(rank) {}
    int world() const override { return 2; }
    int rank() const override { return r; }
    void mean(float*, std::int64_t, Stream) override {}
  };
  Alone a0(0), a1(1);
  const std::vector<Params> alone = run_replicas(s, 2, 1, [&](int r) { return Replica{r ? &a1 : &a0}; }, nullptr);
  const double cg = rel_diff(alone[0].dg, single1.dg);
  std::printf("control (no averaging), one step: critic gradient %.3g\n", cg);
  EXPECT_GT(cg, 1e-2) << "the check must be able to fail";
}

TEST(DataParallel, OneReplicaIsThePlainRunBitForBit) {
  const ToySetup s;
  const Params single = run_single(s, 3);
  ThreadReducerGroup group(1);
  const std::vector<Params> one = run_replicas(s, 1, 3, [&](int) { return Replica{&group.reducer(0)}; }, &group);
  EXPECT_EQ(one[0].g, single.g);
  EXPECT_EQ(one[0].d, single.d);
}

TEST(DataParallel, ABatchThatDoesNotSplitIsRefused) {
  const ToySetup s;
  ThreadReducerGroup group(5);  // 12 rows over 5 replicas
  dgcs::cpu::CpuNnBackend be;
  try {
    GanTrainer t(s.model, s.cfg, be, s.toy.data, &s.phi, Replica{&group.reducer(0)});
    FAIL() << "batch 12 over 5 replicas was taken";
  } catch (const dgcs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("batch 12 does not split over 5 replicas"), std::string::npos) << e.what();
  }
}

}  // namespace
