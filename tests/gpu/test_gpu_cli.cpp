// `dgcs train --device cuda` and `dgcs sample --device cuda` through the real program (issue 11):
// a run resumed from a checkpoint written by itself ends with the bytes of the uninterrupted run,
// a GPU run learns as the CPU run on the same data and seed does (the same held-out metric within
// noise), and the GPU's seeds from one checkpoint equal the CPU's within float rounding.
// Skips where no GPU is (the CI machine); bench/gpu_session.sh runs it on the GPU machine.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../cli_runner.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/device.h"
#endif

namespace {

namespace fs = std::filesystem;
using dgcs::test::CliRun;
using dgcs::test::run_cli;

#if defined(DGCS_WITH_CUDA)

// The held-out mean ||phi||^2 column (heldout_mean_sq) of a train log's rows with a value.
std::vector<double> heldout_sq(const std::string& log) {
  std::istringstream in(dgcs::read_file(log));
  std::string line;
  std::getline(in, line);
  std::vector<double> v;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::istringstream ls(line);
    std::string c;
    while (std::getline(ls, c, ',')) cells.push_back(c);
    if (cells.size() > 9 && cells[9] != "nan") v.push_back(std::stod(cells[9]));
  }
  return v;
}

TEST(GpuCli, TrainsResumesExactlyLearnsAsTheCpuAndSamples) {
  if (dgcs::cuda::cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device (or no driver) here";
  const fs::path dir = fs::temp_directory_path() / ("dgcs_gpu_cli_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto p = [&](const std::string& n) { return (dir / n).string(); };
  CliRun r = run_cli("dataset generate --out '" + p("data") +
                     "' --problems 4 --solutions 2 --test-problems 1 --test-solutions 1 --shard-size 4 --workers 2 --progress log");
  ASSERT_EQ(r.status, 0) << r.out;
  // the architecture and steps of NnCli.EveryTaskLearnsWithTheAnalyticTerm
  const std::string arch = " --encoder-channels 2 --feature-dim 8 --hidden 32,32 --z-dim 4 --batch 16 --critic-steps 1 --seed 3 --beta 10";
  auto train = [&](const std::string& device, const std::string& name, int steps) {
    return run_cli("train --data '" + p("data") + "' --device " + device + " --out '" + p(name + ".safetensors") + "' --log '" +
                   p(name + ".csv") + "' --steps " + std::to_string(steps) + " --eval-every 50 --eval-seeds 16" + arch);
  };
  r = train("cuda", "gpu", 150);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find(", cuda ("), std::string::npos) << r.out;  // the log line names the GPU
  r = train("cuda", "gpu-resumed", 100);
  ASSERT_EQ(r.status, 0) << r.out;
  r = train("cuda", "gpu-resumed", 150);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("resuming"), std::string::npos) << r.out;
  EXPECT_EQ(dgcs::read_file(p("gpu-resumed.safetensors")), dgcs::read_file(p("gpu.safetensors")))
      << "the resumed GPU run does not end where the uninterrupted one does";
  EXPECT_EQ(dgcs::read_file(p("gpu-resumed.csv")), dgcs::read_file(p("gpu.csv")));

  r = train("cpu", "cpu", 150);
  ASSERT_EQ(r.status, 0) << r.out;
  const std::vector<double> g = heldout_sq(p("gpu.csv")), c = heldout_sq(p("cpu.csv"));
  ASSERT_EQ(g.size(), 4u);
  ASSERT_EQ(c.size(), 4u);
  std::printf("  held-out mean ||phi||^2 at steps 0, 50, 100, 150: gpu");
  for (double v : g) std::printf(" %.5g", v);
  std::printf("; cpu");
  for (double v : c) std::printf(" %.5g", v);
  std::printf("\n");
  // Step 0: the same initial parameters and z, so the same seeds within float rounding.
  EXPECT_NEAR(g[0] / c[0], 1.0, 1e-4);
  // Both learn (NnCli's criterion), and end within noise of each other: the two backends' updates
  // differ by rounding only (GpuNnParity), which 150 Adam steps amplify to a few per cent of the
  // metric (the spread between seeds of one backend is larger).
  EXPECT_LT(g.back() / g[0], 0.95) << "the GPU run did not learn";
  EXPECT_LT(c.back() / c[0], 0.95) << "the CPU run did not learn";
  EXPECT_NEAR(g.back() / c.back(), 1.0, 0.2) << "the GPU and CPU runs end at different quality";

  // One checkpoint sampled on both: the same seeds within float rounding (3 layers of FP32 GEMMs).
  const std::string scene = p("scene.json");
  dgcs::write_file_atomic(scene, nlohmann::json::parse(dgcs::read_file(p("data") + "/test/shard-00000.scenes.json")).at(0).dump());
  for (const std::string device : {"cuda", "cpu"}) {
    r = run_cli("sample --model '" + p("gpu.safetensors") + "' --scene '" + scene + "' --n 512 --device " + device + " --out '" +
                p("s-" + device + ".npz") + "'");
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find(" on " + device), std::string::npos) << r.out;
  }
  const auto sg = dgcs::decode_npy(*dgcs::read_npz(p("s-cuda.npz")).find("seeds")).values<double>();
  const auto sc = dgcs::decode_npy(*dgcs::read_npz(p("s-cpu.npz")).find("seeds")).values<double>();
  ASSERT_EQ(sg.size(), sc.size());
  double worst = 0;
  for (size_t i = 0; i < sg.size(); ++i) worst = std::max(worst, std::abs(sg[i] - sc[i]) / (1 + std::abs(sc[i])));
  std::printf("  seeds, gpu vs cpu: worst |difference| / (1 + |cpu|) %.3g over %zu values\n", worst, sg.size());
  EXPECT_LT(worst, 1e-4);

  // --gpus all (issue 16): the seeds of slices on every GPU present are the one GPU's, bit for bit
  // (slices cut at the sampler's 256-row chunks; 600 rows: a tail chunk too), and the GPU projector
  // split over them gives as many certified results. With one GPU this checks the option's path.
  const std::string n600 = " --n 600 --project --projector gpu --workers 4";
  r = run_cli("sample --model '" + p("gpu.safetensors") + "' --scene '" + scene + "' --device cuda" + n600 + " --out '" + p("g1.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("sample --model '" + p("gpu.safetensors") + "' --scene '" + scene + "' --gpus all" + n600 + " --out '" + p("gall.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto one = dgcs::read_npz(p("g1.npz")), all = dgcs::read_npz(p("gall.npz"));
  EXPECT_EQ(dgcs::decode_npy(*all.find("seeds")).values<double>(), dgcs::decode_npy(*one.find("seeds")).values<double>());
  const auto feas1 = dgcs::decode_npy(*one.find("feasible")).values<std::uint8_t>();
  const auto feasn = dgcs::decode_npy(*all.find("feasible")).values<std::uint8_t>();
  std::printf("  --gpus all (%d GPU(s)): feasible %zu of 600, one GPU %zu\n", dgcs::cuda::cuda_device_count(),
              size_t(std::count(feasn.begin(), feasn.end(), 1)), size_t(std::count(feas1.begin(), feas1.end(), 1)));
  EXPECT_EQ(feasn, feas1);
  r = run_cli("sample --model '" + p("gpu.safetensors") + "' --scene '" + scene + "' --gpus " +
              std::to_string(dgcs::cuda::cuda_device_count() + 1) + " --out '" + p("gx.npz") + "'");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("CUDA device(s) present"), std::string::npos) << r.out;
  fs::remove_all(dir);
}

#else

TEST(GpuCli, TrainsResumesExactlyLearnsAsTheCpuAndSamples) {
  GTEST_SKIP() << "dgcs was built without CUDA (DGCS_WITH_CUDA is not defined)";
}

#endif

}  // namespace
