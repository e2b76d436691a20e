// Data-parallel training on GPUs through NCCL (dgcs/kernels/nccl_group.h, issue 16): the
// all-reduce over every GPU present, one GPU's replica against the plain run bit for bit (the
// all-reduce inside the captured step graph), and, where there are two GPUs or more, N replicas
// against one run of the summed batch (the tolerances of tests/test_nn_data_parallel.cpp). NCCL
// is loaded at run time: the tests skip, saying so, where it cannot be loaded and
// DGCS_NCCL_LIBRARY is unset; with DGCS_NCCL_LIBRARY set, failing to load it fails them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "../nn_toy_circles.h"
#include "dgcs/nn/data_parallel.h"
#include "dgcs/nn/gan_trainer.h"
#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/device.h"
#include "dgcs/kernels/nccl_group.h"
#include "dgcs/kernels/nn_backend.h"
#include "dgcs/kernels/nn_graph.h"
#endif

namespace {

#if defined(DGCS_WITH_CUDA)

using namespace dgcs::nn;
using namespace dgcs_test_toy;

// A group over `devices`, or a skip (no GPU, or NCCL not loadable and not asked for).
#define DGCS_NCCL_GROUP_OR_SKIP(var, devices)                                                              \
  if (dgcs::cuda::cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device (or no driver) here";         \
  std::unique_ptr<dgcs::cuda::NcclGroup> var;                                                             \
  try {                                                                                                   \
    var = std::make_unique<dgcs::cuda::NcclGroup>(devices);                                               \
  } catch (const dgcs::Error& e) {                                                                        \
    const char* lib = std::getenv("DGCS_NCCL_LIBRARY");                                                   \
    if ((lib && *lib) || std::string(e.what()).find("cannot load") == std::string::npos) throw;           \
    GTEST_SKIP() << "NCCL is not loadable here (" << e.what() << ")";                                     \
  }                                                                                                       \
  std::printf("  %s\n", var->library().c_str())

std::vector<int> all_devices() {
  std::vector<int> d;
  for (int i = 0; i < dgcs::cuda::cuda_device_count(); ++i) d.push_back(i);
  return d;
}

// fn(r) on every rank's GPU (cuda::on_devices); a rank that fails aborts the group first, so
// that the others are not left waiting in an all-reduce.
void on_ranks(dgcs::cuda::NcclGroup& group, int world, const std::function<void(int)>& fn) {
  dgcs::cuda::on_devices(world, [&](int r) {
    try {
      fn(r);
    } catch (...) {
      group.abort();
      throw;
    }
  });
}

GanTrainConfig gpu_config() {
  GanTrainConfig c = toy_config();
  c.beta = 0;  // the toy's phi is host code; the analytic term's GPU path is the parity harness's
  c.batch = 16;
  c.critic_steps = 2;
  return c;
}

TEST(GpuDataParallel, TheAllReduceAveragesOverEveryGpu) {
  const std::vector<int> devices = all_devices();
  DGCS_NCCL_GROUP_OR_SKIP(group, devices);
  const int world = int(devices.size());
  const std::int64_t n = 100003;  // not a multiple of anything NCCL chunks by
  std::vector<std::vector<float>> got(static_cast<std::size_t>(world));
  on_ranks(*group, world, [&](int r) {
    dgcs::cuda::CudaNnBackend be;
    std::vector<float> host(static_cast<std::size_t>(n));
    for (std::int64_t i = 0; i < n; ++i) host[std::size_t(i)] = float(r + 1) * float(i % 97) * 0.25f;  // exact in float
    Array<float> buf = to_backend(be, host);
    group->reducer(r, be.stream_handle()).mean(buf.data(), n, {});
    got[std::size_t(r)] = to_host(buf);
  });
  // sum over r of (r + 1) k / 4 = k W (W + 1) / 8, divided by W: exact for these small integers' quarters
  for (int r = 0; r < world; ++r)
    for (std::int64_t i = 0; i < n; i += 997) {
      const float want = float(i % 97) * 0.25f * float(world * (world + 1) / 2) / float(world);
      ASSERT_FLOAT_EQ(got[std::size_t(r)][std::size_t(i)], want) << "rank " << r << " element " << i;
    }
  EXPECT_EQ(got.back(), got.front()) << "every rank holds the same bits";
}

TEST(GpuDataParallel, OneGpuReplicaIsThePlainRunBitForBitCapturedToo) {
  DGCS_NCCL_GROUP_OR_SKIP(group, std::vector<int>{0});
  const Toy toy = make_toy(6, 8, 3);
  const GanModel m = toy_model();
  const GanTrainConfig c = gpu_config();
  dgcs::cuda::CudaNnBackend b1, b2;
  GanTrainer plain(m, c, b1, toy.data, nullptr);
  GanTrainer replica(m, c, b2, toy.data, nullptr, Replica{&group->reducer(0, b2.stream_handle())});
  constexpr int kSteps = 4;
  for (int s = 0; s < kSteps; ++s) plain.step();
  replica.step();  // uncaptured, then the all-reduce inside the step graph
  dgcs::cuda::StepGraph graph(replica);
  for (int s = 1; s < kSteps; ++s) graph.replay();
  graph.synchronize();
  std::printf("  captured replica step: %zu graph nodes\n", graph.nodes());
  EXPECT_EQ(replica.generator_params(), plain.generator_params());
  EXPECT_EQ(replica.critic_params(), plain.critic_params());
  EXPECT_EQ(replica.sync_iteration(), kSteps);
}

TEST(GpuDataParallel, ReplicasOnSeveralGpusEqualOneRunOfTheSummedBatch) {
  const std::vector<int> devices = all_devices();
  if (devices.size() < 2) GTEST_SKIP() << "one GPU here: the N >= 2 run needs a machine with several (issue 16)";
  DGCS_NCCL_GROUP_OR_SKIP(group, devices);
  const int world = int(devices.size());
  const Toy toy = make_toy(6, 8, 3);
  const GanModel m = toy_model();
  GanTrainConfig c = gpu_config();
  c.batch = 8 * world;
  c.critic_steps = 1;
  dgcs::cuda::CudaNnBackend b0;
  GanTrainer single(m, c, b0, toy.data, nullptr);
  single.step();
  const std::vector<float> want_dg = to_host(single.critic().grads), want_gg = to_host(single.generator().grads);
  std::vector<std::vector<float>> dg(static_cast<std::size_t>(world)), gg(static_cast<std::size_t>(world));
  on_ranks(*group, world, [&](int r) {
    dgcs::cuda::CudaNnBackend be;
    GanTrainer t(m, c, be, toy.data, nullptr, Replica{&group->reducer(r, be.stream_handle())});
    t.step();
    dg[std::size_t(r)] = to_host(t.critic().grads);
    gg[std::size_t(r)] = to_host(t.generator().grads);
  });
  auto rel = [](const std::vector<float>& a, const std::vector<float>& b) {
    double d = 0, s = 0;
    for (std::size_t i = 0; i < b.size(); ++i) d = std::max(d, double(std::fabs(a[i] - b[i]))), s = std::max(s, double(std::fabs(b[i])));
    return d / std::max(s, 1e-30);
  };
  for (int r = 0; r < world; ++r) {
    EXPECT_EQ(dg[std::size_t(r)], dg[0]) << "rank " << r;
    EXPECT_EQ(gg[std::size_t(r)], gg[0]) << "rank " << r;
  }
  std::printf("  %d GPUs, one step: critic gradient %.3g, generator gradient %.3g (max |diff| / max |g|)\n", world,
              rel(dg[0], want_dg), rel(gg[0], want_gg));
  EXPECT_LT(rel(dg[0], want_dg), 1e-5);
  EXPECT_LT(rel(gg[0], want_gg), 1e-5);
}

TEST(GpuDataParallel, BadGroupsAreRefused) {
  if (dgcs::cuda::cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device (or no driver) here";
  EXPECT_THROW(dgcs::cuda::NcclGroup(std::vector<int>{}), dgcs::Error);
  EXPECT_THROW(dgcs::cuda::NcclGroup(std::vector<int>{dgcs::cuda::cuda_device_count()}), dgcs::Error);
  EXPECT_THROW(dgcs::cuda::NcclGroup(std::vector<int>{0, 0}), dgcs::Error);
}

#else
TEST(GpuDataParallel, NeedsCuda) { GTEST_SKIP() << "dgcs was built without CUDA (DGCS_WITH_CUDA is not defined)"; }
#endif

}  // namespace
