// `--object-frames canonical` end to end (docs/object-frames.md): `dgcs train` records it in the
// checkpoint; `dgcs sample` seeds and projects a scene whose object is turned by pi on its canonical
// twin and writes the rows back in the file's frames, so a scene and its canonical twin get the same
// seeds and solutions up to the exact turn; `dgcs evaluate` takes the model's frames and refuses
// others; bad values are usage errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_runner.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/scenes/object_frames.h"

namespace {

namespace fs = std::filesystem;
using dgcs::test::CliRun;
using dgcs::test::run_cli;

const char* kTiny = " --encoder-channels 2 --feature-dim 8 --hidden 16 --z-dim 4 --batch 4 --critic-steps 1 --seed 3";

std::vector<double> npz_doubles(const std::string& path, const char* name) {
  const dgcs::NpzFile z = dgcs::read_npz(path);
  const auto* e = z.find(name);
  if (!e) return {};
  return dgcs::decode_npy(*e).values<double>();
}

TEST(ObjectFramesCli, CanonicalModelsTrainSampleBackInTheFilesFramesAndEvaluate) {
  const fs::path dir = fs::temp_directory_path() / ("dgcs_object_frames_cli_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto p = [&](const std::string& n) { return (dir / n).string(); };
  CliRun g = run_cli("dataset generate --out '" + p("data") + "' --problems 4 --solutions 2 --test-problems 1 --test-solutions 2"
                     " --shard-size 4 --workers 1 --difficulty easy --progress log");
  ASSERT_EQ(g.status, 0) << g.out;
  const std::string model = p("canon.safetensors");
  CliRun r = run_cli("train --data '" + p("data") + "' --beta 0.1 --device cpu --steps 2 --object-frames canonical --out '" + model + "'" + kTiny);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("canonical object frames: "), std::string::npos) << r.out;
  EXPECT_TRUE(dgcs::nn::load_checkpoint(model).config.canonical_object_frames);
  // resuming with the scenes' frames is another run
  r = run_cli("train --data '" + p("data") + "' --beta 0.1 --device cpu --steps 3 --out '" + model + "'" + kTiny);
  EXPECT_NE(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("object_frames"), std::string::npos) << r.out;

  // a scene whose object is turned (its canonical twin is the other of the pair)
  const auto scenes = nlohmann::json::parse(dgcs::read_file(p("data/train/shard-00000.scenes.json")));
  dgcs::write_file_atomic(p("s0.json"), scenes.at(0).dump());
  dgcs::Scene turned = dgcs::load_scene(p("s0.json")), canon = turned;
  if (!dgcs::to_canonical_object_frames(canon).any()) {  // s0 is canonical: turn it by pi
    auto& q = turned.objects[0].pose.quat_wxyz;
    q = dgcs::Quatd{-q.z, q.y, -q.x, q.w};
  }
  canon = turned;
  dgcs::ObjectTurns turns = dgcs::to_canonical_object_frames(canon);
  ASSERT_TRUE(turns.any());
  dgcs::save_scene(p("turned.json"), turned);
  dgcs::save_scene(p("canon.json"), canon);
  for (const std::string proj : {"", " --project --projector batched --workers 1"}) {
    r = run_cli("sample --model '" + model + "' --scene '" + p("turned.json") + "' --n 6 --seed 2 --device cpu --out '" + p("a.npz") + "'" + proj);
    ASSERT_EQ(r.status, 0) << r.out;
    r = run_cli("sample --model '" + model + "' --scene '" + p("canon.json") + "' --n 6 --seed 2 --device cpu --out '" + p("b.npz") + "'" + proj);
    ASSERT_EQ(r.status, 0) << r.out;
    for (const char* name : {"seeds", "x"}) {
      const std::vector<double> a = npz_doubles(p("a.npz"), name);
      std::vector<double> b = npz_doubles(p("b.npz"), name);
      ASSERT_EQ(a.size(), 6u * 28u) << name;
      ASSERT_EQ(b.size(), a.size()) << name;
      for (int i = 0; i < 6; ++i) dgcs::solution_from_turned_frames("pick-place", turns, b.data() + i * 28, 28);
      EXPECT_EQ(a, b) << name << proj;
      // and not merely equal rows: the turn changed t's position
      EXPECT_NE(a[7], npz_doubles(p("b.npz"), name)[7]) << name;
    }
    const dgcs::NpzFile za = dgcs::read_npz(p("a.npz")), zb = dgcs::read_npz(p("b.npz"));
    EXPECT_EQ(dgcs::decode_npy(*za.find("feasible")).values<std::uint8_t>(), dgcs::decode_npy(*zb.find("feasible")).values<std::uint8_t>());
  }

  const std::string eval = "evaluate --data '" + p("data") + "' --n 2 --test-instances 1 --projector batched --workers 1 --device cpu";
  r = run_cli(eval + " --model '" + model + "'");
  EXPECT_EQ(r.status, 0) << r.out;
  r = run_cli(eval + " --model '" + model + "' --object-frames scene");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("canonical"), std::string::npos) << r.out;
  r = run_cli(eval + " --seeder rand --object-frames canonical");
  EXPECT_EQ(r.status, 0) << r.out;
  r = run_cli(eval + " --seeder rand --object-frames sideways");
  EXPECT_EQ(r.status, 2) << r.out;
  r = run_cli("train --data '" + p("data") + "' --steps 1 --object-frames sideways --out '" + p("x.safetensors") + "'" + kTiny);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--object-frames must be scene or canonical"), std::string::npos) << r.out;
  fs::remove_all(dir);
}

}  // namespace
