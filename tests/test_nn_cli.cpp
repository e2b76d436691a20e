// `dgcs train` and `dgcs sample` through the real program (DGCS_CLI): a tiny dataset, a tiny model
// trained for a few steps, resumed, sampled with projection; bad inputs refused.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli_runner.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/png.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/projection/seeders.h"

namespace {

namespace fs = std::filesystem;

using dgcs::test::CliRun;
using dgcs::test::run_cli;

int csv_rows(const std::string& path) {
  std::istringstream in(dgcs::read_file(path));
  std::string line;
  int n = -1;  // the header
  while (std::getline(in, line))
    if (!line.empty()) ++n;
  return n;
}

const char* kTiny = " --encoder-channels 2 --feature-dim 8 --hidden 16 --z-dim 4 --batch 4 --critic-steps 1 --seed 3";

class NnCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("dgcs_nn_cli_dir_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const CliRun g = run_cli("dataset generate --out '" + (dir_ / "data").string() +
                             "' --problems 4 --solutions 2 --test-problems 0 --shard-size 4 --workers 1 --progress log");
    ASSERT_EQ(g.status, 0) << g.out;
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
  EXPECT_EQ(png.height, 480);
  EXPECT_NE(r.out.find("step 3/3"), std::string::npos) << r.out;
  ASSERT_TRUE(fs::exists(model));
  EXPECT_EQ(csv_rows(log), 3);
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
  EXPECT_EQ(csv_rows(log), 5);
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

TEST_F(NnCli, RefusesBadInputs) {
  CliRun r = run_cli("train --data '" + p("no-such-dir") + "' --out '" + p("x.safetensors") + "' --steps 1");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("no such folder"), std::string::npos) << r.out;
  r = run_cli("train --data '" + p("data") + "' --device cuda --out '" + p("x.safetensors") + "' --steps 1");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("cuda training not implemented yet"), std::string::npos) << r.out;
  r = run_cli("train --data '" + p("data") + "' --device tpu --out '" + p("x.safetensors") + "' --steps 1");
  EXPECT_EQ(r.status, 2) << r.out;
  r = run_cli("train --data '" + p("data") + "' --model factored --out '" + p("x.safetensors") + "' --steps 1");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("not implemented yet"), std::string::npos) << r.out;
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
