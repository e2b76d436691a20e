// `dgcs train` and `dgcs sample` through the real program (DGCS_CLI): a tiny dataset, a tiny model
// trained for a few steps, resumed, sampled with projection; bad inputs refused.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/png.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/factored_checkpoint.h"
#include "dgcs/projection/seeders.h"
#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/device.h"
#endif

namespace {

namespace fs = std::filesystem;

using dgcs::test::CliRun;
using dgcs::test::run_cli;

// The CSV's rows as cells (header first).
std::vector<std::vector<std::string>> csv_cells(const std::string& path) {
  std::istringstream in(dgcs::read_file(path));
  std::string line;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    rows.emplace_back();
    std::istringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) rows.back().push_back(cell);
  }
  return rows;
}

int csv_rows(const std::string& path) {
  std::istringstream in(dgcs::read_file(path));
  std::string line;
  int n = -1;  // the header
  while (std::getline(in, line))
    if (!line.empty()) ++n;
  return n;
}

bool have_gpu() {
#if defined(DGCS_WITH_CUDA)
  return dgcs::cuda::cuda_device_count() > 0;
#else
  return false;
#endif
}

const char* kTiny = " --encoder-channels 2 --feature-dim 8 --hidden 16 --z-dim 4 --batch 4 --critic-steps 1 --seed 3";

class NnCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("dgcs_nn_cli_dir_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const CliRun g = run_cli("dataset generate --out '" + (dir_ / "data").string() +
                             "' --problems 4 --solutions 2 --test-problems 1 --test-solutions 1 --shard-size 4 --workers 1 --progress log");
    ASSERT_EQ(g.status, 0) << g.out;
    const CliRun g2 = run_cli("dataset generate --out '" + (dir_ / "data-notest").string() +
                              "' --problems 4 --solutions 2 --test-problems 0 --shard-size 4 --workers 1 --progress log");
    ASSERT_EQ(g2.status, 0) << g2.out;
    // the first training scene, as a scene file
    const auto scenes = nlohmann::json::parse(dgcs::read_file((dir_ / "data/train/shard-00000.scenes.json").string()));
    dgcs::write_file_atomic((dir_ / "scene.json").string(), scenes.at(0).dump());
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string p(const std::string& name) { return (dir_ / name).string(); }
  static fs::path dir_;
};
fs::path NnCli::dir_;

TEST_F(NnCli, TrainsResumesAndSamples) {
  const std::string data = p("data"), model = p("m.safetensors"), log = p("loss.csv");
  const std::string common = "train --data '" + data + "' --model joint --beta 0.1 --device cpu --out '" + model + "' --log '" + log + "'" + kTiny;
  CliRun r = run_cli(common + " --steps 3 --plot '" + p("loss.png") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const dgcs::PngImage png = dgcs::decode_png(dgcs::read_file(p("loss.png")));
  EXPECT_EQ(png.width, 640);
  EXPECT_EQ(png.height, 800);
  EXPECT_NE(r.out.find("step 3/3"), std::string::npos) << r.out;
  ASSERT_TRUE(fs::exists(model));
  EXPECT_EQ(csv_rows(log), 4);  // step 0 (the held-out metric before training) and 1 .. 3
  dgcs::nn::Checkpoint ck = dgcs::nn::load_checkpoint(model);
  EXPECT_EQ(ck.iteration, 3);
  EXPECT_TRUE(ck.has_training_state);
  EXPECT_EQ(ck.task, "pick-place");
  EXPECT_DOUBLE_EQ(ck.config.beta, 0.1);

  // resumed to 5 steps: the log keeps its rows and grows
  r = run_cli(common + " --steps 5");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("resuming"), std::string::npos) << r.out;
  EXPECT_EQ(dgcs::nn::load_checkpoint(model).iteration, 5);
  EXPECT_EQ(csv_rows(log), 6);
  // ... and is the run an uninterrupted one would have made, byte for byte
  const std::string model2 = p("m2.safetensors"), log2 = p("loss2.csv");
  r = run_cli("train --data '" + data + "' --model joint --beta 0.1 --device cpu --out '" + model2 + "' --log '" + log2 + "' --steps 5" + kTiny);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(dgcs::read_file(log2), dgcs::read_file(log));
  EXPECT_EQ(dgcs::read_file(model2), dgcs::read_file(model));

  // another setting is refused, the checkpoint untouched
  r = run_cli("train --data '" + data + "' --beta 0.2 --out '" + model + "' --steps 6" + kTiny);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("cannot resume"), std::string::npos) << r.out;
  EXPECT_EQ(dgcs::nn::load_checkpoint(model).iteration, 5);

  // samples, projected: the solve layout that `dgcs check` reads
  const std::string s = p("s.npz");
  r = run_cli("sample --model '" + model + "' --scene '" + p("scene.json") + "' --n 4 --project --workers 1 --out '" + s + "' --seed 5");
  ASSERT_EQ(r.status, 0) << r.out;
  const dgcs::NpzFile z = dgcs::read_npz(s);
  for (const char* name : {"seeds", "x", "feasible", "status", "iterations", "wall_ms", "layout"}) ASSERT_NE(z.find(name), nullptr) << name;
  const auto x = dgcs::decode_npy(*z.find("x"));
  ASSERT_EQ(x.shape.size(), 2u);
  EXPECT_EQ(x.shape[0], 4u);
  const auto feasible = dgcs::decode_npy(*z.find("feasible")).values<std::uint8_t>();
  ASSERT_EQ(feasible.size(), 4u);
  bool any = false;  // not asserted: the model is untrained (with this seed the rows usually project)
  for (auto f : feasible) any = any || f;
  if (any) {
    r = run_cli("check '" + p("scene.json") + "' '" + s + "' --row 0");
    EXPECT_EQ(r.status, 0) << r.out;
    r = run_cli("render '" + p("scene.json") + "' --out '" + p("r.png") + "' --solutions '" + s + "'");
    EXPECT_EQ(r.status, 0) << r.out;
  } else {
    EXPECT_NE(run_cli("check '" + p("scene.json") + "' '" + s + "' --row 0").status, 0);
  }
  // without projection: the raw seeds
  r = run_cli("sample --model '" + model + "' --scene '" + p("scene.json") + "' --n 3 --out '" + p("raw.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(dgcs::decode_npy(*dgcs::read_npz(p("raw.npz")).find("x")).shape[0], 3u);
}

// --replicas N on the CPU: the data-parallel path of `dgcs train` (threads averaging through
// ThreadReducerGroup; the GPUs' is the same code with NCCL) against the plain run of the same
// batch. The generator's parameters agree within 1e-6 after 4 steps, 1 % of one Adam step at
// lr 1e-4 (measured 1.5e-8 joint, 3.7e-9 factored: the gradients differ by the batch sums' order,
// ~1e-7 relative; components whose gradient is ~0 can drift by up to lr, see
// test_nn_data_parallel.cpp, but none did here); the replicas' checkpoint resumes with one replica;
// refusals name what is wrong.
TEST_F(NnCli, ReplicasTrainTheRunOfTheSummedBatch) {
  const std::string data = p("data"), one = p("dp1.safetensors"), two = p("dp2.safetensors");
  const std::string tiny = " --encoder-channels 2 --feature-dim 8 --hidden 16 --z-dim 4 --batch 8 --critic-steps 1 --seed 3 --eval-every 0";
  const std::string base = "train --data '" + data + "' --beta 0.1 --device cpu --steps 4" + tiny;
  CliRun r = run_cli(base + " --out '" + one + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli(base + " --replicas 2 --out '" + two + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("2 replicas on CPU threads"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("4 rows each"), std::string::npos) << r.out;
  const dgcs::nn::Checkpoint a = dgcs::nn::load_checkpoint(one), b = dgcs::nn::load_checkpoint(two);
  EXPECT_EQ(b.iteration, 4);
  EXPECT_EQ(b.config.batch, 8) << "the checkpoint holds the whole batch";
  ASSERT_EQ(a.generator.size(), b.generator.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.generator.size(); ++i) worst = std::max(worst, double(std::fabs(a.generator[i] - b.generator[i])));
  std::printf("max |generator param, 2 replicas - 1|: %.3g\n", worst);
  EXPECT_LT(worst, 1e-6);
  // resumed with one replica to 5 steps
  r = run_cli("train --data '" + data + "' --beta 0.1 --device cpu --steps 5" + tiny + " --out '" + two + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(dgcs::nn::load_checkpoint(two).iteration, 5);
  // refusals
  r = run_cli(base + " --replicas 3 --out '" + p("dp3.safetensors") + "'");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--batch 8 does not split over 3 replicas"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(p("dp3.safetensors")));
  r = run_cli(base + " --replicas 2 --gpus 2 --out '" + p("dp3.safetensors") + "'");
  EXPECT_EQ(r.status, 2) << r.out;
  r = run_cli(base + " --gpus 1 --out '" + p("dp3.safetensors") + "'");
  EXPECT_EQ(r.status, 2) << r.out << "--gpus with --device cpu";
  r = run_cli(base + " --replicas 0 --out '" + p("dp3.safetensors") + "'");
  EXPECT_EQ(r.status, 2) << r.out;
  // the factored model: every factor's generator as the plain run's
  r = run_cli(base + " --model factored --out '" + p("df1.safetensors") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli(base + " --model factored --replicas 2 --out '" + p("df2.safetensors") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("2 replicas on CPU threads"), std::string::npos) << r.out;
  const dgcs::nn::FactoredCheckpoint fa = dgcs::nn::load_factored_checkpoint(p("df1.safetensors")),
                                     fb = dgcs::nn::load_factored_checkpoint(p("df2.safetensors"));
  ASSERT_EQ(fa.generator.size(), fb.generator.size());
  double fworst = 0;
  for (std::size_t k = 0; k < fa.generator.size(); ++k) {
    ASSERT_EQ(fa.generator[k].size(), fb.generator[k].size());
    for (std::size_t i = 0; i < fa.generator[k].size(); ++i)
      fworst = std::max(fworst, double(std::fabs(fa.generator[k][i] - fb.generator[k][i])));
  }
  std::printf("max |factored generator param, 2 replicas - 1|: %.3g over %zu factors\n", fworst, fa.generator.size());
  EXPECT_LT(fworst, 1e-6);
  if (!have_gpu()) {
    r = run_cli("train --data '" + data + "' --beta 0.1 --steps 4" + tiny + " --gpus 2 --out '" + p("dp3.safetensors") + "'");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("--gpus 2: 0 CUDA device(s) present"), std::string::npos) << r.out;
  }
  EXPECT_FALSE(fs::exists(p("dp3.safetensors")));
  // sample and solve: --gpus refused where it cannot mean anything
  const std::string sample = "sample --model '" + one + "' --scene '" + p("scene.json") + "' --n 8 --out '" + p("dp.npz") + "'";
  r = run_cli(sample + " --gpus 1 --device cpu");
  EXPECT_EQ(r.status, 2) << r.out;
  r = run_cli(sample + " --gpus 0");
  EXPECT_EQ(r.status, 2) << r.out;
  r = run_cli("solve '" + p("scene.json") + "' --n 4 --gpus 1 --projector ipopt --out '" + p("dp.npz") + "'");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--gpus splits the GPU projector"), std::string::npos) << r.out;
  if (!have_gpu()) {
    r = run_cli(sample + " --gpus 2");
    EXPECT_EQ(r.status, 1) << r.out;
    r = run_cli("solve '" + p("scene.json") + "' --n 4 --gpus all --projector gpu --out '" + p("dp.npz") + "'");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("--gpus all: no CUDA device"), std::string::npos) << r.out;
  }
  EXPECT_FALSE(fs::exists(p("dp.npz")));
}

TEST_F(NnCli, LogsTheHeldOutMetric) {
  // The test split's scene, every 2 steps: at step 0 (before training), 2 and 4; the metric moves
  // with the parameters; without a test split the last train instances are held out.
  const std::string log = p("held.csv");
  CliRun r = run_cli("train --data '" + p("data") + "' --beta 1 --out '" + p("held.safetensors") + "' --log '" + log +
                     "' --steps 4 --eval-every 2 --eval-seeds 8" + kTiny);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("held-out metric every 2 steps on the first 1 scenes of the test split"), std::string::npos) << r.out;
  const auto rows = csv_cells(log);
  ASSERT_EQ(rows.size(), 6u);
  ASSERT_EQ(rows[0].size(), 12u);
  EXPECT_EQ(rows[0][9], "heldout_mean_sq");
  EXPECT_EQ(rows[0][10], "heldout_median_max_violation");
  EXPECT_EQ(rows[1][0], "0");
  EXPECT_EQ(rows[1][1], "nan");  // no losses before the first step
  for (int i : {1, 3, 5}) {
    ASSERT_EQ(rows[size_t(i)].size(), 12u);
    const double sq = std::stod(rows[size_t(i)][9]), med = std::stod(rows[size_t(i)][10]);
    EXPECT_TRUE(std::isfinite(sq) && sq > 0) << i;
    EXPECT_TRUE(std::isfinite(med) && med > 0) << i;
  }
  for (int i : {2, 4}) EXPECT_EQ(rows[size_t(i)][9], "nan") << i;
  EXPECT_NE(rows[1][9], rows[5][9]) << "the metric must move with the model";
  EXPECT_NE(rows[1][10], rows[5][10]);
  // the same run gives the same metric (fixed z per scene)
  r = run_cli("train --data '" + p("data") + "' --beta 1 --out '" + p("held2.safetensors") + "' --log '" + p("held2.csv") +
              "' --steps 4 --eval-every 2 --eval-seeds 8" + kTiny);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(dgcs::read_file(p("held2.csv")), dgcs::read_file(log));
  // no test split: the last train instance is held out (and not trained on)
  r = run_cli("train --data '" + p("data-notest") + "' --out '" + p("held3.safetensors") + "' --steps 1 --eval-scenes 1" + kTiny);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("the last 1 train instances (no test split)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("6 solutions of 3 instances"), std::string::npos) << r.out;
  r = run_cli("train --data '" + p("data-notest") + "' --out '" + p("held4.safetensors") + "' --steps 1 --eval-scenes 4" + kTiny);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("too few to hold out --eval-scenes 4"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(p("held4.safetensors")));
}

TEST_F(NnCli, RefusesBadDataNumbersAndOutputs) {
  const std::string data = p("data"), out = p("bad.safetensors");
  auto train = [&](const std::string& extra) { return run_cli("train --out '" + out + "' --steps 1" + std::string(kTiny) + " " + extra); };
  auto expect = [&](const CliRun& r, int status, const std::string& text) {
    EXPECT_EQ(r.status, status) << r.out;
    EXPECT_NE(r.out.find(text), std::string::npos) << "expected '" << text << "' in: " << r.out;
    EXPECT_FALSE(fs::exists(out)) << "nothing may be written: " << r.out;
  };
  // the data
  expect(train("--data '" + p("scene.json") + "'"), 1, "not a folder");
  fs::create_directories(p("empty"));
  expect(train("--data '" + p("empty") + "'"), 1, "no manifest.json");
  fs::create_directories(p("broken"));
  dgcs::write_file_atomic(p("broken/manifest.json"), "{\"format\": \"dgcs-dataset\", \"shards\": [");
  expect(train("--data '" + p("broken") + "'"), 1, "not JSON");
  dgcs::write_file_atomic(p("broken/manifest.json"), "{\"format\": \"dgcs-dataset\", \"shards\": [{\"split\": 3}]}");
  expect(train("--data '" + p("broken") + "'"), 1, "malformed manifest");
  dgcs::write_file_atomic(p("broken/manifest.json"), "{\"format\": \"dgcs-dataset\", \"spec\": {\"task\": \"mobile\"}, \"shards\": []}");
  expect(train("--data '" + p("broken") + "'"), 1, "a dataset of task 'mobile'");
  // a damaged shard: one byte of tau changed
  fs::copy(data, p("damaged"), fs::copy_options::recursive);
  {
    std::string bytes = dgcs::read_file(p("damaged/train/shard-00000.tau.npy"));
    bytes[bytes.size() / 2] ^= 0x40;
    dgcs::write_file_atomic(p("damaged/train/shard-00000.tau.npy"), bytes);
  }
  expect(train("--data '" + p("damaged") + "'"), 1, "fails its checksums");
  // numbers
  expect(train("--data '" + data + "' --beta -1"), 2, "--beta must be >= 0");
  expect(train("--data '" + data + "' --beta nan"), 2, "not a finite number");
  const std::string bare = "train --data '" + data + "' --out '" + out + "' --steps 1 --encoder-channels 2 --feature-dim 8 --hidden 16 ";
  expect(run_cli(bare + "--batch 0"), 2, "--batch must be in");
  expect(run_cli(bare + "--critic-steps 0"), 2, "--critic-steps must be in");
  expect(run_cli(bare + "--z-dim 0"), 2, "--z-dim must be in");
  expect(train("--data '" + data + "' --eval-every -1"), 2, "--eval-every must be >= 0");
  expect(train("--data '" + data + "' --threads 0"), 2, "--threads must be in");
  expect(train("--data '" + data + "' --hidden 16,0"), 2, "--hidden");
  // outputs
  expect(run_cli("train --data '" + data + "' --out '" + p("no-dir/m.safetensors") + "' --steps 1" + kTiny), 1, "does not exist");
  expect(run_cli("train --data '" + data + "' --out '" + p("empty") + "' --steps 1" + kTiny), 1, "is a folder");
  expect(train("--data '" + data + "' --log '" + out + "'"), 2, "three different files");
  // an --out that is not a checkpoint is refused and left as it was
  dgcs::write_file_atomic(p("notes.txt"), "my notes");
  CliRun r = run_cli("train --data '" + data + "' --out '" + p("notes.txt") + "' --steps 1" + kTiny);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("is not a dgcs checkpoint to resume"), std::string::npos) << r.out;
  EXPECT_EQ(dgcs::read_file(p("notes.txt")), "my notes");

  // dgcs sample
  const std::string s = p("bad.npz");
  auto sample = [&](const std::string& args) { return run_cli("sample " + args); };
  auto expect_s = [&](const CliRun& rr, int status, const std::string& text) {
    EXPECT_EQ(rr.status, status) << rr.out;
    EXPECT_NE(rr.out.find(text), std::string::npos) << "expected '" << text << "' in: " << rr.out;
    EXPECT_FALSE(fs::exists(s)) << rr.out;
  };
  expect_s(sample("--model '" + p("notes.txt") + "' --scene '" + p("scene.json") + "' --out '" + s + "'"), 1, "not a usable dgcs checkpoint");
  expect_s(sample("--model '" + p("nothing.safetensors") + "' --scene '" + p("scene.json") + "' --out '" + s + "'"), 1, "no such file");
  ASSERT_EQ(run_cli("train --data '" + data + "' --out '" + p("ok.safetensors") + "' --steps 1 --eval-every 0" + kTiny).status, 0);
  expect_s(sample("--model '" + p("ok.safetensors") + "' --scene '" + p("scene.json") + "' --out '" + s + "' --n 0"), 2, "--n must be in");
  expect_s(sample("--model '" + p("ok.safetensors") + "' --scene '" + p("notes.txt") + "' --out '" + s + "'"), 1, "notes.txt");
  expect_s(sample("--model '" + p("ok.safetensors") + "' --scene '" + p("scene.json") + "' --out '" + p("no-dir/s.npz") + "'"), 1, "does not exist");
  const std::string before = dgcs::read_file(p("ok.safetensors"));
  r = sample("--model '" + p("ok.safetensors") + "' --scene '" + p("scene.json") + "' --out '" + p("ok.safetensors") + "'");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("would be overwritten"), std::string::npos) << r.out;
  EXPECT_EQ(dgcs::read_file(p("ok.safetensors")), before);
}

// Every task trains and samples (issue 10); a model of one task refuses a scene of another, naming both.
TEST_F(NnCli, EveryTaskTrainsAndSamples) {
  for (const std::string task : {"handover", "assembly"}) {
    const std::string data = p("data-" + task), model = p(task + ".safetensors"), scene = p(task + "-scene.json");
    CliRun r = run_cli("dataset generate --task " + task + " --out '" + data +
                       "' --problems 3 --solutions 2 --test-problems 1 --test-solutions 1 --shard-size 4 --workers 1 --progress log");
    ASSERT_EQ(r.status, 0) << r.out;
    r = run_cli("train --data '" + data + "' --out '" + model + "' --steps 2 --eval-every 1 --eval-seeds 2" + std::string(kTiny));
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("dgcs train: " + task), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("critic input standard"), std::string::npos) << r.out;
    const auto scenes = nlohmann::json::parse(dgcs::read_file(data + "/train/shard-00000.scenes.json"));
    dgcs::write_file_atomic(scene, scenes.at(0).dump());
    r = run_cli("sample --model '" + model + "' --scene '" + scene + "' --n 4 --project --workers 1 --out '" + p(task + ".npz") + "'");
    ASSERT_EQ(r.status, 0) << r.out;
    const dgcs::NpzFile z = dgcs::read_npz(p(task + ".npz"));
    ASSERT_NE(z.find("x"), nullptr);
    EXPECT_EQ(dgcs::decode_npy(*z.find("x")).shape, (std::vector<std::size_t>{4, 62}));
    // the pick-place model of the suite on this task's scene, and this model on a pick-place scene
    ASSERT_EQ(run_cli("train --data '" + p("data") + "' --out '" + p("pp.safetensors") + "' --steps 1 --eval-every 0" + kTiny).status, 0);
    r = run_cli("sample --model '" + p("pp.safetensors") + "' --scene '" + scene + "' --out '" + p("wrong.npz") + "'");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("trained for task \"pick-place\", not \"" + task + "\""), std::string::npos) << r.out;
    r = run_cli("sample --model '" + model + "' --scene '" + p("scene.json") + "' --out '" + p("wrong.npz") + "'");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("trained for task \"" + task + "\", not \"pick-place\""), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(p("wrong.npz")));
  }
}

// The short version of docs/nn.md's runs (issue 10): on every task a tiny run (150 steps at Adam's
// lr 1e-4) with the analytic term lowers the held-out mean ||phi||^2 of the seeds (the test split's
// scene, never trained on) below its value at step 0, while the control without it (beta 0, the
// same steps and draws) moves away from the manifold. Measured (the runs are deterministic):
// end / start 0.78 (pick-place), 0.87 (handover), 0.77 (assembly) with beta 10; 50, 117, 56 with
// beta 0.
TEST_F(NnCli, EveryTaskLearnsWithTheAnalyticTerm) {
  const std::string arch = " --encoder-channels 2 --feature-dim 8 --hidden 32,32 --z-dim 4 --batch 16 --critic-steps 1 --seed 3";
  for (const std::string task : {"pick-place", "handover", "assembly"}) {
    const std::string data = task == "pick-place" ? p("data") : p("learn-" + task);
    if (task != "pick-place") {
      const CliRun g = run_cli("dataset generate --task " + task + " --out '" + data +
                               "' --problems 3 --solutions 2 --test-problems 1 --test-solutions 1 --shard-size 4 --workers 1 --progress log");
      ASSERT_EQ(g.status, 0) << g.out;
    }
    double ratio[2] = {0, 0};
    for (int with_phi : {1, 0}) {
      const std::string name = task + (with_phi ? "-beta" : "-nobeta");
      const CliRun r = run_cli("train --data '" + data + "' --out '" + p(name + ".safetensors") + "' --log '" + p(name + ".csv") +
                               "' --steps 150 --eval-every 150 --eval-seeds 16 --beta " + (with_phi ? "10" : "0") + arch);
      ASSERT_EQ(r.status, 0) << r.out;
      const auto rows = csv_cells(p(name + ".csv"));
      ASSERT_EQ(rows.size(), 152u);
      ratio[with_phi] = std::stod(rows.back()[9]) / std::stod(rows[1][9]);
    }
    std::printf("%s: held-out mean ||phi||^2 end / start: beta 10 %.3f, beta 0 %.3f\n", task.c_str(), ratio[1], ratio[0]);
    EXPECT_LT(ratio[1], 0.95) << task << ": the analytic term did not teach the generator";
    EXPECT_GT(ratio[0], 2.0) << task << ": the control without the analytic term did not drift (the check shows nothing)";
  }
}

// `dgcs model strip` keeps the networks (the same seeds) and drops the optimizer state; `info` reads it.
TEST_F(NnCli, ModelStripKeepsTheNetworksAndDropsTheState) {
  const std::string ck = p("strip-ck.safetensors"), m = p("strip-m.safetensors");
  ASSERT_EQ(run_cli("train --data '" + p("data") + "' --out '" + ck + "' --steps 2 --eval-every 0" + kTiny).status, 0);
  CliRun r = run_cli("model strip --in '" + ck + "' --out '" + m + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const dgcs::nn::Checkpoint a = dgcs::nn::load_checkpoint(ck), b = dgcs::nn::load_checkpoint(m);
  EXPECT_TRUE(a.has_training_state);
  EXPECT_FALSE(b.has_training_state);
  EXPECT_EQ(a.generator, b.generator);
  EXPECT_EQ(a.critic, b.critic);
  EXPECT_LT(fs::file_size(m) * 2, fs::file_size(ck));
  for (const std::string& f : {ck, m})
    ASSERT_EQ(run_cli("sample --model '" + f + "' --scene '" + p("scene.json") + "' --n 3 --device cpu --out '" + f + ".npz'").status, 0);
  EXPECT_EQ(dgcs::decode_npy(*dgcs::read_npz(ck + ".npz").find("seeds")).values<double>(),
            dgcs::decode_npy(*dgcs::read_npz(m + ".npz").find("seeds")).values<double>());
  r = run_cli("model info '" + m + "' --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("task"), "pick-place");
  EXPECT_EQ(j.at("training_state"), false);
  EXPECT_EQ(j.at("generator_parameters"), a.generator.size());
  // a stripped model cannot be resumed; bad inputs are refused, naming them
  r = run_cli("train --data '" + p("data") + "' --out '" + m + "' --steps 3 --eval-every 0" + kTiny);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("without training state"), std::string::npos) << r.out;
  r = run_cli("model strip --in '" + p("scene.json") + "' --out '" + p("x.safetensors") + "'");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("not a usable dgcs checkpoint"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(p("x.safetensors")));
  EXPECT_EQ(run_cli("model strip --in '" + m + "' --out '" + m + "'").status, 2);
  EXPECT_EQ(run_cli("model frobnicate").status, 2);
}

TEST_F(NnCli, RefusesBadInputs) {
  CliRun r = run_cli("train --data '" + p("no-such-dir") + "' --out '" + p("x.safetensors") + "' --steps 1");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("no such folder"), std::string::npos) << r.out;
  if (!have_gpu()) {  // --device cuda on a machine without one: refused, saying why (tests/gpu/ runs it where one is)
    r = run_cli("train --data '" + p("data") + "' --device cuda --out '" + p("x.safetensors") + "' --steps 1");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_TRUE(r.out.find("--device cuda: no CUDA device") != std::string::npos ||
                r.out.find("--device cuda: this dgcs was built without CUDA") != std::string::npos)
        << r.out;
    r = run_cli("sample --model '" + p("no-such.safetensors") + "' --scene '" + p("scene.json") + "' --device cuda --out '" + p("y.npz") + "'");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("--device cuda: "), std::string::npos) << r.out;
  }
  r = run_cli("train --data '" + p("data") + "' --device tpu --out '" + p("x.safetensors") + "' --steps 1");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--device must be cpu, cuda or auto, got 'tpu'"), std::string::npos) << r.out;
  r = run_cli("train --data '" + p("data") + "' --model structured --out '" + p("x.safetensors") + "' --steps 1");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--model must be joint or factored"), std::string::npos) << r.out;
  r = run_cli("train --data '" + p("data") + "' --model factored --critic-input identity --out '" + p("x.safetensors") + "' --steps 1");
  EXPECT_EQ(r.status, 2) << r.out;
  r = run_cli("train --data '" + p("data") + "' --model joint --betas t=1 --out '" + p("x.safetensors") + "' --steps 1");
  EXPECT_EQ(r.status, 2) << r.out;
  r = run_cli("train --data '" + p("data") + "' --out '" + p("x.safetensors") + "' --steps 1 --plot '" + p("x.png") + "'");
  EXPECT_EQ(r.status, 2) << r.out;  // --plot without --log
  r = run_cli("train --data '" + p("data") + "' --out '" + p("x.safetensors") + "' --steps 0");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_FALSE(fs::exists(p("x.safetensors")));
  r = run_cli("sample --model '" + p("no-such.safetensors") + "' --scene '" + p("scene.json") + "' --out '" + p("y.npz") + "'");
  EXPECT_EQ(r.status, 1) << r.out;
  r = run_cli("sample --model '" + p("no-such.safetensors") + "' --scene '" + p("scene.json") + "' --out '" + p("y.npz") + "' --workers 2");
  EXPECT_EQ(r.status, 2) << r.out;  // --workers without --project
  EXPECT_FALSE(fs::exists(p("y.npz")));
}

}  // namespace
