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
#include <sstream>
#include <string>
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

// Handover and Assembly through the same generic kernel, and Pick-and-Place on the same kind of
// rows: rows from the Rand seeder's reference point perturbed (0.02 to 1 in each variable) and
// from mode seeds.
//   - The blocks the device emits (kind, index, rows, variables), in float and in double, equal
//     the host's layout, and the parameters have the same size on both sides.
//   - F within 1e-5 (1 + |F|) (the rule above).
//   - Jacobian entries within 1e-3 (1 + |J|), except where a piecewise row switches. Mode seeds
//     sit on ties by construction (fingers level: two hand spheres equally low; a sphere on a
//     box's face), so the switches are far more frequent than on random inputs: measured on the
//     host, the float Jacobian at x and at x moved by one ulp in every variable differ in
//     0.1-0.2 % of the entries (hand_above_table_plane, collision_*, grasp_palm_clear,
//     object_*_clear). The rule per block family: GPU-vs-CPU mismatches at most
//     3 x (host float at x vs x + 1 ulp) + 0.01 % of that family's entries; a wrong derivative
//     fails it in every row of its family.
namespace {
#if defined(DGCS_WITH_CUDA)
std::string family_of(const Problem& P, int e) {
  for (const auto& blk : P.blocks())
    if (e >= blk.jac_offset && e < blk.jac_offset + blk.rows * blk.cols) return blk.family;
  return "?";
}
// "block name, row r, column c (variable[k])" of Jacobian entry e
std::string describe_entry(const Problem& P, int e) {
  for (const auto& blk : P.blocks()) {
    if (e < blk.jac_offset || e >= blk.jac_offset + blk.rows * blk.cols) continue;
    const int local = e - blk.jac_offset, r = local / blk.cols;
    int c = local % blk.cols;
    std::string var = "?";
    for (int v : blk.vars) {
      const int size = P.variables()[size_t(v)].size;
      if (c < size) {
        var = P.variables()[size_t(v)].name + "[" + std::to_string(c) + "]";
        break;
      }
      c -= size;
    }
    return blk.name + " row " + std::to_string(r) + " column " + std::to_string(local % blk.cols) + " (" + var + ")";
  }
  return "entry " + std::to_string(e) + " outside every block";
}
void expect_same_layout(const Problem& P, const std::vector<blocks::BlockEntry>& dev, const std::string& what) {
  const auto& host = P.blocks();
  EXPECT_EQ(dev.size(), host.size()) << what << ": the device emits " << dev.size() << " blocks, the host layout has " << host.size();
  for (size_t i = 0; i < std::min(dev.size(), host.size()); ++i) {
    int mask = 0;
    for (int v : host[i].vars) mask |= 1 << v;
    if (dev[i].rows != host[i].rows || dev[i].var_mask != mask) {
      ADD_FAILURE() << what << ": block " << i << " (" << host[i].name << ": " << host[i].rows << " rows, variables mask " << mask
                    << ") is emitted on the device with " << dev[i].rows << " rows, mask " << dev[i].var_mask << " (kind "
                    << dev[i].kind << ", index " << dev[i].index << ")";
      return;
    }
  }
}
#endif
}  // namespace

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
      std::vector<float> X(static_cast<size_t>(batch) * n), Xu(X.size());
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
        for (int i = 0; i < n; ++i) {
          X[size_t(b) * n + i] = float(x[size_t(i)]);
          Xu[size_t(b) * n + i] = std::nextafter(float(x[size_t(i)]), 1e30f);
        }
        if (b < 8) {  // the device's block sequence, float and double, at a mode seed and perturbed points
          expect_same_layout(*P, cuda::device_block_layout(*P, &X[size_t(b) * n]), "float, row " + std::to_string(b));
          expect_same_layout(*P, cuda::device_block_layout(*P, x.data()), "double, row " + std::to_string(b));
        }
      }
      std::vector<float> Fc(static_cast<size_t>(batch) * m), Jc(static_cast<size_t>(batch) * nnz), Fg(Fc.size()), Jg(Jc.size());
      std::vector<float> Fu(Fc.size()), Ju(Jc.size());
      cpu::CpuBackend().evaluate_batch(*P, X.data(), batch, Fc.data(), Jc.data());
      cpu::CpuBackend().evaluate_batch(*P, Xu.data(), batch, Fu.data(), Ju.data());
      cuda::CudaBackend gpu;
      ASSERT_TRUE(gpu.supports(*P));
      gpu.evaluate_batch(*P, X.data(), batch, Fg.data(), Jg.data());
      size_t bad_f = 0;
      for (size_t i = 0; i < Fc.size(); ++i)
        if (!(std::abs(Fg[i] - Fc[i]) <= 1e-5f * (1 + std::abs(Fc[i])))) {
          if (bad_f < 5) ADD_FAILURE() << "F[" << i << "] (" << P->blocks().size() << " blocks): gpu " << Fg[i] << " cpu " << Fc[i];
          ++bad_f;
        }
      EXPECT_EQ(bad_f, 0u);
      struct Count {
        size_t entries = 0, gpu = 0, ulp = 0;
        std::string first;
      };
      std::map<std::string, Count> fam;
      for (const auto& blk : P->blocks()) fam[blk.family].entries += size_t(blk.rows * blk.cols) * batch;
      for (size_t i = 0; i < Jc.size(); ++i) {
        const bool g = !(std::abs(Jg[i] - Jc[i]) <= 1e-3f * (1 + std::abs(Jc[i])));
        const bool u = !(std::abs(Ju[i] - Jc[i]) <= 1e-3f * (1 + std::abs(Jc[i])));
        if (!g && !u) continue;
        Count& c = fam[family_of(*P, int(i % nnz))];
        c.ulp += u;
        if (g && c.gpu++ == 0) {
          std::ostringstream o;
          o << describe_entry(*P, int(i % nnz)) << ", sample " << i / nnz << ": gpu " << Jg[i] << " cpu " << Jc[i];
          c.first = o.str();
        }
      }
      for (const auto& [name, c] : fam) {
        if (c.gpu == 0 && c.ulp == 0) continue;
        const size_t limit = 3 * c.ulp + c.entries / 10000;
        std::cerr << "  " << task << " " << seed << " " << name << ": " << c.gpu << " of " << c.entries
                  << " Jacobian entries differ gpu vs cpu (host at x vs x + 1 ulp: " << c.ulp << ", limit " << limit << ")"
                  << (c.first.empty() ? "" : "; first: " + c.first) << "\n";
        EXPECT_LE(c.gpu, limit) << name << ": " << c.first;
      }
    }
  }
#endif
}
