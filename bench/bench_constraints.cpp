// Constraint evaluation speed: phi(x) and its Jacobian for Pick-and-Place, one sample on the
// CPU (double and float, with and without Jacobian), batches over the CPU backend's threads,
// and batches on the GPU (CUDA backend, device-resident buffers; transfers excluded and, in
// a second benchmark, included).
//   build/bench/bench_constraints --benchmark_out=out/bench/constraints.json
#include <benchmark/benchmark.h>

#include <vector>

#include "dgcs/cpu/cpu_backend.h"
#include "dgcs/math/philox.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/scenes/pick_place_sampler.h"
#if defined(DGCS_WITH_CUDA)
#include <cuda_runtime.h>

#include "dgcs/cuda/cuda_backend.h"
#include "dgcs/cuda/device.h"
#endif

using namespace dgcs;

namespace {

// Random points near a sampled scene's goal, joints uniform within limits.
std::vector<double> random_points(const Scene& s, int batch, std::uint64_t seed) {
  PhiloxStream rng(seed, 0);
  std::vector<double> X(size_t(batch) * pick_place::kNumX);
  for (int b = 0; b < batch; ++b) {
    double* x = &X[size_t(b) * pick_place::kNumX];
    x[0] = s.goals[0].pose.position.x + rng.uniform(-0.1, 0.1);
    x[1] = s.goals[0].pose.position.y + rng.uniform(-0.1, 0.1);
    x[2] = rng.uniform(0, 0.1);
    Quatd q = normalized(Quatd{rng.normal(), rng.normal(), rng.normal(), rng.normal()});
    x[3] = q.w; x[4] = q.x; x[5] = q.y; x[6] = q.z;
    for (int i = 7; i < 10; ++i) x[i] = rng.uniform(-0.05, 0.05);
    q = normalized(Quatd{rng.normal(), rng.normal(), rng.normal(), rng.normal()});
    x[10] = q.w; x[11] = q.x; x[12] = q.y; x[13] = q.z;
    for (int r = 0; r < 2; ++r)
      for (int i = 0; i < 7; ++i) x[14 + 7 * r + i] = rng.uniform(panda::kJointLower[i], panda::kJointUpper[i]);
  }
  return X;
}

const PickPlaceProblem& problem() {
  static const PickPlaceProblem P(sample_pick_place_scene(1));
  return P;
}

template <class T>
void BM_CpuSingle(benchmark::State& state) {
  const auto& P = problem();
  const auto Xd = random_points(sample_pick_place_scene(1), 256, 7);
  const std::vector<T> X(Xd.begin(), Xd.end());
  std::vector<T> f(P.num_constraints()), J(P.jacobian_nnz());
  const bool jac = state.range(0) != 0;
  size_t i = 0;
  for (auto _ : state) {
    P.evaluate(&X[(i++ % 256) * pick_place::kNumX], f.data(), jac ? J.data() : nullptr);
    benchmark::DoNotOptimize(f.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["rows"] = P.num_constraints();
  state.counters["nnz"] = P.jacobian_nnz();
}
BENCHMARK_TEMPLATE(BM_CpuSingle, double)->Arg(0)->Arg(1)->ArgName("jacobian");
BENCHMARK_TEMPLATE(BM_CpuSingle, float)->Arg(0)->Arg(1)->ArgName("jacobian");

void BM_CpuBatch(benchmark::State& state) {
  const auto& P = problem();
  const int batch = int(state.range(0));
  const auto Xd = random_points(sample_pick_place_scene(1), batch, 8);
  const std::vector<float> X(Xd.begin(), Xd.end());
  std::vector<float> F(size_t(batch) * P.num_constraints()), J(size_t(batch) * P.jacobian_nnz());
  const cpu::CpuBackend cpu;
  for (auto _ : state) {
    cpu.evaluate_batch(P, X.data(), batch, F.data(), J.data());
    benchmark::DoNotOptimize(F.data());
  }
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["threads"] = cpu.threads();
}
BENCHMARK(BM_CpuBatch)->Arg(1024)->Arg(16384)->UseRealTime()->Unit(benchmark::kMillisecond);

#if defined(DGCS_WITH_CUDA)
void BM_GpuBatch(benchmark::State& state) {
  if (cuda::cuda_device_count() == 0) {
    state.SkipWithError("no CUDA device");
    return;
  }
  const auto& P = problem();
  const int batch = int(state.range(0));
  const bool jac = state.range(1) != 0;
  const int m = P.num_constraints(), nnz = P.jacobian_nnz();
  const auto Xd = random_points(sample_pick_place_scene(1), batch, 9);
  const std::vector<float> X(Xd.begin(), Xd.end());
  cuda::DeviceBuffer<pick_place::Params<float>> d_params(1);
  d_params.copy_from_host(&P.params_float(), 1);
  cuda::DeviceBuffer<float> d_X(X.size()), d_F(size_t(batch) * m), d_J(jac ? size_t(batch) * nnz : 0);
  d_X.copy_from_host(X.data(), X.size());
  for (auto _ : state) {
    cuda::evaluate_pick_place_device(d_params.data(), d_X.data(), batch, m, nnz, d_F.data(), jac ? d_J.data() : nullptr,
                                     nullptr);
    DGCS_CUDA_CHECK(cudaDeviceSynchronize());
  }
  state.SetItemsProcessed(state.iterations() * batch);
}
BENCHMARK(BM_GpuBatch)->Args({1024, 1})->Args({16384, 0})->Args({16384, 1})->Args({131072, 1})
    ->ArgNames({"batch", "jacobian"})->UseRealTime()->Unit(benchmark::kMicrosecond);

void BM_GpuBatchWithTransfers(benchmark::State& state) {
  if (cuda::cuda_device_count() == 0) {
    state.SkipWithError("no CUDA device");
    return;
  }
  const auto& P = problem();
  const int batch = int(state.range(0));
  const auto Xd = random_points(sample_pick_place_scene(1), batch, 10);
  const std::vector<float> X(Xd.begin(), Xd.end());
  std::vector<float> F(size_t(batch) * P.num_constraints()), J(size_t(batch) * P.jacobian_nnz());
  const cuda::CudaBackend gpu;
  for (auto _ : state) gpu.evaluate_batch(P, X.data(), batch, F.data(), J.data());
  state.SetItemsProcessed(state.iterations() * batch);
}
BENCHMARK(BM_GpuBatchWithTransfers)->Arg(16384)->UseRealTime()->Unit(benchmark::kMillisecond);
#endif

}  // namespace

BENCHMARK_MAIN();
