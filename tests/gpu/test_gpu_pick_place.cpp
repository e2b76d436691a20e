// The CUDA backend's constraints (one generic kernel per task, kernels/src/constraint_kernels.cu)
// against the CPU reference on fresh random inputs: Pick-and-Place on several sampled scenes and
// the hand-made one, then Handover and Assembly on sampled scenes with the same rule. Skips,
// saying why, without CUDA/GPU.
//
// Tolerance: both sides run the same template in float32; they differ by the GPU's fused
// multiply-adds and its sin/cos, i.e. a few ulps per operation through 7 joint transforms:
// |F_gpu - F_cpu_float| <= 1e-5 (1 + |F|) (metres; 1e-5 m is ~100 float32 ulps at 1 m). A
// nearest sphere or a face region may switch between the two where two candidates are within
// rounding of each other; then the Jacobian row differs while the value agrees, so Jacobian
// entries must agree within 1e-3 (1 + |J|) in at least 99.99% of entries (measured on the
// H100: 7 of 3.9 million differed, all in one row).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>
#include <vector>

#include "dgcs/cpu/cpu_backend.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/scenes/pick_place_sampler.h"
#include "dgcs/scenes/task.h"
#include "../fixtures.h"
#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/cuda_backend.h"
#include "dgcs/cuda/device.h"
#endif

using namespace dgcs;

TEST(GpuPickPlace, MatchesCpuReferenceOnRandomInputs) {
#if !defined(DGCS_WITH_CUDA)
  GTEST_SKIP() << "dgcs was built without CUDA (DGCS_WITH_CUDA is not defined)";
#else
  if (cuda::cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device (or no driver) here";
  std::vector<Scene> scenes = {test::hand_made_pick_place().scene};
  for (std::uint64_t seed = 1; seed <= 3; ++seed) scenes.push_back(sample_pick_place_scene(seed));
  PhiloxStream rng(41, 0);
  for (const Scene& scene : scenes) {
  SCOPED_TRACE("scene seed " + std::to_string(scene.seed));
  PickPlaceProblem P(scene);
  const int batch = 4096, n = P.num_variables(), m = P.num_constraints(), nnz = P.jacobian_nnz();
  std::vector<float> X(static_cast<size_t>(batch) * n);
  for (int b = 0; b < batch; ++b) {
    const auto x = test::random_pick_place_x(rng, scene);
    for (int i = 0; i < n; ++i) X[size_t(b) * n + i] = float(x[i]);
  }
  std::vector<float> Fc(static_cast<size_t>(batch) * m), Jc(static_cast<size_t>(batch) * nnz), Fg(Fc.size()), Jg(Jc.size());
  cpu::CpuBackend().evaluate_batch(P, X.data(), batch, Fc.data(), Jc.data());
  cuda::CudaBackend gpu;
  ASSERT_TRUE(gpu.supports(P));
  gpu.evaluate_batch(P, X.data(), batch, Fg.data(), Jg.data());
  size_t bad_f = 0, bad_j = 0;
  for (size_t i = 0; i < Fc.size(); ++i)
    if (!(std::abs(Fg[i] - Fc[i]) <= 1e-5f * (1 + std::abs(Fc[i])))) {
      if (bad_f < 5) ADD_FAILURE() << "F[" << i << "]: gpu " << Fg[i] << " cpu " << Fc[i];
      ++bad_f;
    }
  std::map<std::string, size_t> bad_by_family;
  for (size_t i = 0; i < Jc.size(); ++i) {
    if (std::abs(Jg[i] - Jc[i]) <= 1e-3f * (1 + std::abs(Jc[i]))) continue;
    ++bad_j;
    const int e = int(i % nnz);
    for (const auto& blk : P.blocks())
      if (e >= blk.jac_offset && e < blk.jac_offset + blk.rows * blk.cols) {
        if (bad_by_family[blk.family]++ == 0)
          std::cerr << "  first Jacobian mismatch: " << blk.name << " entry " << e - blk.jac_offset << " sample " << i / nnz << ": gpu " << Jg[i]
                        << " cpu " << Jc[i] << "\n";
      }
  }
  for (const auto& [fam, count] : bad_by_family) std::cerr << "  Jacobian mismatches in " << fam << ": " << count << "\n";
  EXPECT_EQ(bad_f, 0u);
  EXPECT_LE(bad_j, Jc.size() / 10000) << bad_j << " of " << Jc.size() << " Jacobian entries differ";
  // values only (no Jacobian) give the same F
  std::vector<float> Fg2(Fc.size());
  gpu.evaluate_batch(P, X.data(), batch, Fg2.data(), nullptr);
  EXPECT_EQ(Fg2, Fg);
  }
#endif
}

// Handover and Assembly through the same generic kernel: F within 1e-5 (1 + |F|) and Jacobian
// entries within 1e-3 (1 + |J|) in 99.99% of entries (the rule above), rows from the Rand seeder's
// reference point perturbed (0.02 to 1 in each variable) and from mode seeds.
TEST(GpuConstraints, TwoRobotTasksMatchCpuReferenceOnRandomInputs) {
#if !defined(DGCS_WITH_CUDA)
  GTEST_SKIP() << "dgcs was built without CUDA (DGCS_WITH_CUDA is not defined)";
#else
  if (cuda::cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device (or no driver) here";
  for (const char* task : {"handover", "assembly", "pick-place"}) {
    const TaskSpec& spec = task_spec(task);
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      SCOPED_TRACE(std::string(task) + " scene seed " + std::to_string(seed));
      const auto P = spec.make_problem(spec.sample_scene(seed));
      const int batch = 2048, n = P->num_variables(), m = P->num_constraints(), nnz = P->jacobian_nnz();
      PhiloxStream rng(seed, 5);
      std::vector<float> X(static_cast<size_t>(batch) * n);
      const auto modes = spec.modes(*P);
      for (int b = 0; b < batch; ++b) {
        std::vector<double> x;
        if (b % 4 == 0) {
          x = spec.mode_seed(*P, modes[size_t(b / 4) % modes.size()], rng);
        } else {
          x = spec.reference_point(*P);
          const double spread = b % 4 == 1 ? 0.02 : (b % 4 == 2 ? 0.2 : 1.0);
          for (int i = 0; i < n; ++i) x[size_t(i)] += spread * rng.uniform(-1, 1);
        }
        for (int i = 0; i < n; ++i) X[size_t(b) * n + i] = float(x[size_t(i)]);
      }
      std::vector<float> Fc(static_cast<size_t>(batch) * m), Jc(static_cast<size_t>(batch) * nnz), Fg(Fc.size()), Jg(Jc.size());
      cpu::CpuBackend().evaluate_batch(*P, X.data(), batch, Fc.data(), Jc.data());
      cuda::CudaBackend gpu;
      ASSERT_TRUE(gpu.supports(*P));
      gpu.evaluate_batch(*P, X.data(), batch, Fg.data(), Jg.data());
      size_t bad_f = 0, bad_j = 0;
      for (size_t i = 0; i < Fc.size(); ++i)
        if (!(std::abs(Fg[i] - Fc[i]) <= 1e-5f * (1 + std::abs(Fc[i])))) {
          if (bad_f < 5) ADD_FAILURE() << "F[" << i << "] (" << P->blocks().size() << " blocks): gpu " << Fg[i] << " cpu " << Fc[i];
          ++bad_f;
        }
      for (size_t i = 0; i < Jc.size(); ++i)
        if (!(std::abs(Jg[i] - Jc[i]) <= 1e-3f * (1 + std::abs(Jc[i])))) ++bad_j;
      EXPECT_EQ(bad_f, 0u);
      EXPECT_LE(bad_j, Jc.size() / 10000) << bad_j << " of " << Jc.size() << " Jacobian entries differ";
    }
  }
#endif
}
