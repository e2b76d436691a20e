// Training steps per second of the CUDA network backend at the default architecture (docs/nn.md:
// GanModelConfig defaults, x_dim 28; no analytic term; 5 critic updates + 1 generator update a
// step), batch 64 / 256 / 1024, uncaptured (GanTrainer::enqueue_step) and replayed from a CUDA
// graph (dgcs::cuda::StepGraph). Prints the GPU's name and one JSON line per measurement.
// Then generator inference in seeds per second, one shared scene (batch 4096 .. 2^20) and a scene
// per seed (256, 1024). Compare with bench/torch_gan_step.py run on the same GPU in the same call.
// Usage: bench_nn_gpu [steps per measurement, default 50] [batches, default 64,256,1024]
#include <cuda_runtime.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "dgcs/cuda/device.h"
#include "dgcs/kernels/nn_backend.h"
#include "dgcs/kernels/nn_graph.h"
#include "dgcs/math/philox.h"
#include "dgcs/nn/gan_trainer.h"

using namespace dgcs::nn;

namespace {

GanDataset synthetic(const GanModel& m, int instances, int rows) {
  dgcs::PhiloxStream r(1, 2);
  GanDataset d;
  d.tau = Tensor({instances, 4, 64, 128});
  for (std::int64_t i = 0; i < d.tau.size(); ++i) d.tau[i] = float(r.uniform());
  d.x = Tensor({std::int64_t(rows), m.x_dim});
  for (std::int64_t i = 0; i < d.x.size(); ++i) d.x[i] = float(r.uniform(-1, 1));
  for (int i = 0; i < rows; ++i) d.instance.push_back(i % instances);
  return d;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  if (dgcs::cuda::cuda_device_count() == 0) {
    std::printf("bench_nn_gpu: no CUDA device; nothing to measure\n");
    return 0;
  }
  const int steps = argc > 1 ? std::atoi(argv[1]) : 50;
  std::vector<int> batches = {64, 256, 1024};
  if (argc > 2) {
    batches.clear();
    std::stringstream ss(argv[2]);
    for (std::string t; std::getline(ss, t, ',');) batches.push_back(std::atoi(t.c_str()));
  }
  cudaDeviceProp prop{};
  DGCS_CUDA_CHECK(cudaGetDeviceProperties(&prop, 0));
  std::printf("bench_nn_gpu: GPU %s, %d SMs; FP32 (no TF32), default architecture, x_dim 28, 5 critic + 1 generator updates a step\n",
              prop.name, prop.multiProcessorCount);
  GanModelConfig mc;
  mc.x_dim = 28;
  const GanModel model = make_gan_model(mc);
  const GanDataset data = synthetic(model, 64, 2048);
  dgcs::cuda::CudaNnBackend be;
  for (int B : batches) {
    GanTrainConfig c;
    c.batch = B;
    c.seed = 1;
    GanTrainer tr(model, c, be, data, nullptr);
    tr.step();  // sizes the buffers
    tr.step();
    auto t0 = std::chrono::steady_clock::now();
    for (int s = 0; s < steps; ++s) tr.enqueue_step();
    const GanStepLog log = tr.last_log();  // synchronizes
    const double eager = steps / seconds_since(t0);
    dgcs::cuda::StepGraph g(tr);
    g.replay();
    g.synchronize();
    t0 = std::chrono::steady_clock::now();
    for (int s = 0; s < steps; ++s) g.replay();
    g.synchronize();
    const double graph = steps / seconds_since(t0);
    std::printf("{\"bench\": \"dgcs_cuda_step\", \"gpu\": \"%s\", \"batch\": %d, \"steps\": %d, \"eager_steps_per_s\": %.2f, "
                "\"graph_steps_per_s\": %.2f, \"graph_nodes\": %zu, \"critic_loss\": %.5g}\n",
                prop.name, B, steps, eager, graph, g.nodes(), double(log.critic.loss));
    std::fflush(stdout);
  }

  // Generator inference (seeds per second): G(z, tau) with z drawn on the device, (a) one shared
  // scene (tau_rows 1: the encoder once, its features broadcast to every row), batch up to 2^20,
  // and (b) a scene per seed (the encoder on every row). Output stays on the device.
  std::vector<float> gp_host(std::size_t(conditional_param_count(model.generator)));
  {
    dgcs::PhiloxStream r(7, 0);
    for (float& v : gp_host) v = float(r.normal() * 0.05);
  }
  Array<float> gp = to_backend(be, gp_host.data(), std::int64_t(gp_host.size()));
  std::vector<float> tau_host(std::size_t(4 * 64 * 128) * 1024);
  {
    dgcs::PhiloxStream r(8, 0);
    for (float& v : tau_host) v = float(r.uniform());
  }
  Array<float> tau_all = to_backend(be, tau_host.data(), std::int64_t(tau_host.size()));
  auto ws = be.make_workspace();
  for (int per_seed : {0, 1}) {
    for (int n : per_seed ? std::vector<int>{256, 1024} : std::vector<int>{4096, 65536, 1 << 20}) {
      auto ctx = be.make_context(model.generator, n);
      Array<float> z(be, std::int64_t(n) * model.z_dim);
      const int tau_rows = per_seed ? n : 1;
      be.draw_normal(1, {0, nullptr}, 0, 0, z.size(), z.data(), {});
      be.forward(model.generator, gp.data(), z.data(), tau_all.data(), tau_rows, *ctx, *ws, {});  // warm-up, sizes buffers
      be.synchronize({});
      const int reps = n >= (1 << 20) ? 5 : 20;
      const auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < reps; ++k) be.forward(model.generator, gp.data(), z.data(), tau_all.data(), tau_rows, *ctx, *ws, {});
      be.synchronize({});
      const double sps = double(n) * reps / seconds_since(t0);
      std::printf("{\"bench\": \"dgcs_cuda_generator\", \"gpu\": \"%s\", \"scene\": \"%s\", \"batch\": %d, \"seeds_per_s\": %.4g}\n",
                  prop.name, per_seed ? "per seed" : "shared", n, sps);
      std::fflush(stdout);
    }
  }
  return 0;
}
