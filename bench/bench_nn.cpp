// Training speed of the generative model on the CPU reference backend (docs/nn.md, "Speed"):
// one GanTrainer::step() (critic_steps critic updates + one generator update) at the default
// architecture (docs/nn.md: 4 x 64 x 128 tau, encoder 16-32-64-64, MLPs 3 x 256, x_dim 28), on
// synthetic data (random tau and x; no analytic term: it is the problem's cost, not the
// network's), against the thread count of the ops (dgcs::cpu::nn::set_num_threads).
//
//   build/bench/bench_nn --benchmark_out=bench/results/nn_step.json
// Environment: DGCS_BENCH_BATCH (default 64), DGCS_BENCH_CRITIC_STEPS (default 5),
// DGCS_BENCH_MAX_THREADS (default 2).
// Benchmarks:
//   NnTrainStep/threads:T       one trainer step (the unit of `dgcs train`)
//   NnGeneratorForward/threads:T  G(z, tau) on one batch
//   NnCriticLossGrad/threads:T    the critic's loss and parameter gradient on one batch
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <vector>

#include "dgcs/cpu/nn_backend.h"
#include "dgcs/cpu/nn_parallel.h"
#include "dgcs/math/philox.h"
#include "dgcs/nn/gan_trainer.h"

namespace {

using namespace dgcs::nn;

int env_int(const char* name, int dflt) {
  const char* v = std::getenv(name);
  return v && *v ? std::max(1, std::atoi(v)) : dflt;
}

struct Setup {
  GanModel model;
  GanTrainConfig config;
  GanDataset data;
  Setup() {
    GanModelConfig mc;
    mc.x_dim = 28;
    model = make_gan_model(mc);
    config.batch = env_int("DGCS_BENCH_BATCH", 64);
    config.critic_steps = env_int("DGCS_BENCH_CRITIC_STEPS", 5);
    config.seed = 1;
    // At least one instance per batch row: NnGeneratorForward reads B taus, NnCriticLossGrad 2 B rows.
    const int instances = std::max(64, config.batch), per = 2;
    dgcs::PhiloxStream rng(11, 0);
    data.tau = Tensor({instances, 4, 64, 128});
    for (float& v : data.tau.values()) v = float(rng.uniform());
    data.x = Tensor({instances * per, 28});
    for (float& v : data.x.values()) v = float(rng.uniform(-1, 1));
    for (int i = 0; i < instances * per; ++i) data.instance.push_back(i / per);
  }
};

const Setup& setup() {
  static const Setup s;
  return s;
}

void NnTrainStep(benchmark::State& state) {
  dgcs::cpu::nn::set_num_threads(int(state.range(0)));
  const Setup& s = setup();
  dgcs::cpu::CpuNnBackend be;
  GanTrainer tr(s.model, s.config, be, s.data, nullptr);
  tr.step();  // warm: buffers allocated
  for (auto _ : state) benchmark::DoNotOptimize(tr.step());
  state.counters["steps_per_s"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["batch"] = s.config.batch;
  state.counters["critic_steps"] = s.config.critic_steps;
  dgcs::cpu::nn::set_num_threads(1);
}

void NnGeneratorForward(benchmark::State& state) {
  dgcs::cpu::nn::set_num_threads(int(state.range(0)));
  const Setup& s = setup();
  dgcs::cpu::CpuNnBackend be;
  GanTrainer tr(s.model, s.config, be, s.data, nullptr);
  const int B = s.config.batch;
  const Array<float> z = to_backend(be, std::vector<float>(std::size_t(B) * s.model.z_dim, 0.5f));
  const Array<float> tau = to_backend(be, s.data.tau.data(), std::int64_t(B) * numel(s.model.tau_shape));
  auto ctx = be.make_context(s.model.generator, B);
  auto ws = be.make_workspace();
  for (auto _ : state) be.forward(s.model.generator, tr.generator().params.data(), z.data(), tau.data(), B, *ctx, *ws, {});
  dgcs::cpu::nn::set_num_threads(1);
}

void NnCriticLossGrad(benchmark::State& state) {
  dgcs::cpu::nn::set_num_threads(int(state.range(0)));
  const Setup& s = setup();
  dgcs::cpu::CpuNnBackend be;
  GanTrainer tr(s.model, s.config, be, s.data, nullptr);
  const int B = s.config.batch;
  NetState d = make_net_state(be, tr.critic_params());
  const Array<float> eps = to_backend(be, std::vector<float>(std::size_t(B), 0.3f));
  const Array<float> x = to_backend(be, s.data.x.data(), std::int64_t(2 * B) * 28);
  const Array<float> tau = to_backend(be, s.data.tau.data(), std::int64_t(B) * numel(s.model.tau_shape));
  Array<CriticLossValues> out(be, 1);
  auto ws = be.make_workspace();
  for (auto _ : state) be.critic_loss_grad(s.model.critic, d, x.data(), x.data() + 28 * B, eps.data(), tau.data(), B, 10.f, out.data(), *ws, {});
  dgcs::cpu::nn::set_num_threads(1);
}

void thread_args(benchmark::internal::Benchmark* b) {
  for (int t = 1; t <= env_int("DGCS_BENCH_MAX_THREADS", 2); t *= 2) b->Arg(t);
  b->ArgName("threads")->Unit(benchmark::kMillisecond)->UseRealTime();
}

BENCHMARK(NnTrainStep)->Apply(thread_args)->MinTime(5.0);
BENCHMARK(NnGeneratorForward)->Apply(thread_args);
BENCHMARK(NnCriticLossGrad)->Apply(thread_args);

}  // namespace

BENCHMARK_MAIN();
