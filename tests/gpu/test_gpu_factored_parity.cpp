// The factored trainer on real Pick-and-Place problems, CPU against CUDA, with the analytic term:
// the case GpuNnParity.FactoredStepsInBothPhases leaves out (it has beta 0 and joint-kind variables
// only). Why (2026-12-25, docs/factored.md "CPU and GPU training differ"): with the same data, seed
// and settings, Structure NN + analytical trained on an H200 logged a summed ||phi_v||^2 of 3.5 at
// step 125 and a held-out mean of 3.39 at step 1000; on the dev box's CPU, 2.26 at step 100 and
// 1.40 at step 600. The joint model's two runs agree (held out 0.799 / 0.802 at step 1000).
// Checked here, on three easy scenes, pose variables (p, t) and joints (q1, q2), beta 10, each
// factor's block weights and bound rows as `dgcs train --model factored` prepares them:
//  - each factor's analytic term (sq and gradient) on both backends for the same rows;
//  - three training steps from the same state (check_training's tolerances and Adam settings);
//  - ancestral samples from the same parameters.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "dgcs/backend.h"
#include "dgcs/cpu/cpu_backend.h"
#include "dgcs/cpu/nn_backend.h"
#include "dgcs/nn/factored_model.h"
#include "dgcs/nn/factored_trainer.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/factor_channels.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tau.h"
#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/cuda_backend.h"
#include "dgcs/cuda/device.h"
#include "dgcs/kernels/nn_backend.h"
#endif

namespace {

using namespace dgcs::nn;

#if defined(DGCS_WITH_CUDA)
double nmse(const std::vector<float>& gpu, const std::vector<float>& cpu, double* worst = nullptr) {
  double num = 0, den = 0, w = 0;
  for (std::size_t i = 0; i < cpu.size() && i < gpu.size(); ++i) {
    const double d = double(gpu[i]) - double(cpu[i]);
    num += d * d, den += double(cpu[i]) * double(cpu[i]);
    w = std::max(w, std::fabs(d));
  }
  if (worst) *worst = w;
  if (gpu.size() != cpu.size() || !std::isfinite(num)) return INFINITY;
  return den > 0 ? num / den : num;
}
void expect_nmse(const std::string& what, const std::vector<float>& gpu, const std::vector<float>& cpu, double tol) {
  double worst = 0;
  const double e = nmse(gpu, cpu, &worst);
  std::printf("  parity %s: n %zu, NMSE %g (tolerance %g), max |diff| %g\n", what.c_str(), cpu.size(), e, tol, worst);
  EXPECT_LE(e, tol) << what;
}
void expect_rel(const std::string& what, double gpu, double cpu, double rel) {
  std::printf("  parity %s: gpu %.9g cpu %.9g\n", what.c_str(), gpu, cpu);
  EXPECT_LE(std::fabs(gpu - cpu), rel * std::max(1.0, std::fabs(cpu))) << what;
}
std::vector<float> delta(const std::vector<float>& a, const std::vector<float>& a0) {
  std::vector<float> d(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) d[i] = a[i] - a0[i];
  return d;
}
#endif

TEST(GpuFactoredParity, PickPlaceWithTheAnalyticTermStepsAndSamplesAlike) {
#if !defined(DGCS_WITH_CUDA)
  GTEST_SKIP() << "dgcs was built without CUDA";
#else
  if (dgcs::cuda::cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device (or no driver) here";
  const dgcs::TaskSpec& task = dgcs::task_spec("pick-place");
  std::vector<dgcs::Scene> scenes;
  std::vector<std::unique_ptr<dgcs::Problem>> owned;
  std::vector<const dgcs::Problem*> problems;
  for (std::uint64_t s = 1; s <= 3; ++s) {
    scenes.push_back(task.sample_scene(s, dgcs::Difficulty::kEasy));
    owned.push_back(task.make_problem(scenes.back()));
    problems.push_back(owned.back().get());
  }
  const dgcs::Problem& P = *problems[0];
  const int X = P.num_variables(), per = 16, rows = per * 3;
  GanDataset data;
  std::vector<float> x;
  for (int i = 0; i < 3; ++i)
    for (auto s : dgcs::rand_seeds(*problems[std::size_t(i)], task.reference_point(*problems[std::size_t(i)]), 11 + i, per)) {
      for (int q : {3, 10}) {  // unit quaternions (p's, t's), as data rows hold
        double n = 0;
        for (int j = 0; j < 4; ++j) n += s[std::size_t(q + j)] * s[std::size_t(q + j)];
        for (int j = 0; j < 4; ++j) s[std::size_t(q + j)] /= std::sqrt(n);
      }
      x.insert(x.end(), s.begin(), s.end());
      data.instance.push_back(i);
    }
  data.x = Tensor({rows, X}, x);
  std::vector<float> tau;
  for (const auto& sc : scenes) {
    const dgcs::Tau t = dgcs::render_tau(sc);
    tau.insert(tau.end(), t.data.begin(), t.data.end());
  }
  data.tau = Tensor({3, dgcs::Tau::kChannels, dgcs::Tau::kHeight, dgcs::Tau::kWidth}, tau);
  FactoredModelConfig mc;
  mc.z_dim = 4;
  mc.encoder_channels = {2};
  mc.feature_dim = 8;
  mc.generator_hidden = mc.critic_hidden = {32};
  mc.tau_shape = {dgcs::Tau::kChannels, dgcs::Tau::kHeight, dgcs::Tau::kWidth};
  const FactoredModel m = make_factored_model(P.variables(), P.sampling_order(), P.lower(), P.upper(), data.x.data(), rows, mc,
                                              [](const std::string& v) { return dgcs::factor_tau_channels("pick-place", v); },
                                              [](const std::string&) { return 10.0; });
  dgcs::cpu::CpuBackend ccb(1);
  dgcs::cuda::CudaBackend gcb;
  std::vector<std::unique_ptr<dgcs::ProblemBatch>> own;
  std::vector<const dgcs::ProblemBatch*> phi_c, phi_g;
  for (const FactorNet& f : m.factors) {
    dgcs::BatchOptions o;
    o.block_weight = factor_block_weight(P.variables(), P.sampling_order(), f.variable);
    o.bound_weights.assign(P.variables().size(), 0.0);
    for (std::size_t k = 0; k < P.variables().size(); ++k)
      if (P.variables()[k].name == f.variable) o.bound_weights[k] = 1.0;
    own.push_back(ccb.prepare(problems, o));
    phi_c.push_back(own.back().get());
    own.push_back(gcb.prepare(problems, o));
    phi_g.push_back(own.back().get());
  }
  dgcs::cpu::CpuNnBackend cpu;
  dgcs::cuda::CudaNnBackend gpu;

  // 1. each factor's analytic term on the same rows (float32 on both; the CPU folds in double)
  for (std::size_t k = 0; k < m.factors.size(); ++k) {
    std::vector<float> sq_c(static_cast<std::size_t>(rows)), g_c(static_cast<std::size_t>(rows) * X);
    phi_c[k]->violation_sq(data.x.data(), data.instance.data(), rows, sq_c.data(), g_c.data(), nullptr);
    const Array<float> xa = to_backend(gpu, data.x.data(), std::int64_t(rows) * X);
    const Array<int> ia = to_backend(gpu, data.instance.data(), rows);
    Array<float> sq_g(gpu, rows), g_g(gpu, std::int64_t(rows) * X);
    phi_g[k]->violation_sq(xa.data(), ia.data(), rows, sq_g.data(), g_g.data(), nullptr);
    // sums of ~100 squared rows in float32 against double: 1e-8
    expect_nmse("phi_" + m.factors[k].variable + " sq", to_host(sq_g), sq_c, 1e-8);
    expect_nmse("phi_" + m.factors[k].variable + " gradient", to_host(g_g), g_c, 1e-8);
  }

  // 2. three steps from the same state (the GPU trainer resumes from the CPU's checkpoint)
  GanTrainConfig c;
  c.batch = 16;
  c.critic_steps = 2;
  c.seed = 2026;
  c.adam_generator = c.adam_critic = {1e-3, 0.5, 0.9, 0.5};  // eps 0.5: see check_training
  FactoredTrainer tc(m, c, cpu, data, phi_c);
  for (int s = 0; s < 3; ++s) {
    const FactoredCheckpoint ck = tc.checkpoint("pick-place", P.variables());
    FactoredTrainer tg(ck, gpu, data, phi_g);
    const FactoredStepLog lc = tc.step(), lg = tg.step();
    const std::string at = "pick-place factored step " + std::to_string(s + 1);
    for (std::size_t k = 0; k < m.factors.size(); ++k) {
      const std::string v = at + " " + m.factors[k].variable;
      expect_rel(v + " critic loss", lg.factors[k].critic.loss, lc.factors[k].critic.loss, 1e-4);
      expect_rel(v + " adversarial", lg.factors[k].generator.adversarial, lc.factors[k].generator.adversarial, 1e-4);
      expect_rel(v + " analytic", lg.factors[k].generator.analytic, lc.factors[k].generator.analytic, 1e-4);
      expect_nmse(v + " generator update", delta(tg.generator_params_host(k), ck.generator[k]),
                  delta(tc.generator_params_host(k), ck.generator[k]), 1e-6);
    }
  }

  // 3. ancestral samples from the same parameters
  const FactoredCheckpoint ck = tc.checkpoint("pick-place", P.variables());
  std::vector<Array<float>> pg;
  std::vector<const float*> gp_c, gp_g;
  for (std::size_t k = 0; k < m.factors.size(); ++k) {
    gp_c.push_back(ck.generator[k].data());
    pg.push_back(to_backend(gpu, ck.generator[k]));
    gp_g.push_back(pg.back().data());
  }
  const int n = 64;
  std::vector<float> xc(std::size_t(n) * X), xg(std::size_t(n) * X);
  sample_factored(cpu, m, gp_c, tau.data(), n, 5, 0, xc.data());
  sample_factored(gpu, m, gp_g, tau.data(), n, 5, 0, xg.data());
  expect_nmse("ancestral samples", xg, xc, 1e-8);
#endif
}

}  // namespace
