// The trained models in models/ (issue 14): `dgcs sample` without --model finds the task's shipped
// model, and its seeds project feasibly more often than Rand's on scenes no training set has.
// CPU only, small n: 4 fresh scenes x 16 seeds per seeder, Ipopt with max_iter 150 and no wall-clock
// budget, so that the counts do not depend on the machine's load (the same counts on every run).
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <unistd.h>
#include <vector>

#include "cli_runner.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tasks.h"

namespace {

namespace fs = std::filesystem;
using dgcs::test::CliRun;
using dgcs::test::run_cli;

// The tasks whose model is shipped: each must be there (a missing file fails, never skips).
const std::vector<std::string> kShippedTasks = {"pick-place", "handover", "assembly"};

// Scene seeds far from every dataset's train range (instance i of seed 0 is scene i) and from the
// test range (2^31 + j): fresh scenes.
const std::vector<int> kFreshSceneSeeds = {900001, 900002, 900003, 900004};

struct Counts {
  long long model = 0, rand = 0, seeds = 0;
};

class ShippedModel : public ::testing::TestWithParam<std::string> {};

TEST_P(ShippedModel, IsFoundWithoutModelAndProjectsMoreOftenThanRandOnFreshScenes) {
  const std::string task = GetParam();
  const fs::path shipped = fs::path(DGCS_SOURCE_DIR) / "models" / (task + ".safetensors");
  ASSERT_TRUE(fs::is_regular_file(shipped)) << shipped << " is not in the repository";
  ASSERT_TRUE(fs::is_regular_file(fs::path(DGCS_SOURCE_DIR) / "models" / (task + ".md"))) << "no model card for " << task;

  const fs::path dir = fs::temp_directory_path() / ("dgcs_shipped_" + std::to_string(::getpid()) + "_" + task);
  fs::create_directories(dir);
  Counts c;
  std::string per_scene;
  for (const int seed : kFreshSceneSeeds) {
    const std::string scene = (dir / ("scene" + std::to_string(seed) + ".json")).string();
    CliRun r = run_cli("scene new --task " + task + " --seed " + std::to_string(seed) + " --out '" + scene + "'");
    ASSERT_EQ(r.status, 0) << r.out;

    const std::string model_out = (dir / "model.npz").string();
    r = run_cli("sample --scene '" + scene + "' --n 16 --seed 3 --device cpu --rand-share 0 --project --workers 2 --max-iter 150 "
                "--time-budget-ms 0 --out '" + model_out + "'");  // the model alone (the default mixes in Rand seeds)
    ASSERT_EQ(r.status, 0) << r.out;
    // "dgcs sample: 16 seeds from PATH (step K) ..." and "  feasible:   F / 16 ..."
    const std::string from = "seeds from ";
    const size_t a = r.out.find(from), b = r.out.find(" (step ");
    ASSERT_TRUE(a != std::string::npos && b != std::string::npos && b > a) << r.out;
    EXPECT_EQ(fs::canonical(r.out.substr(a + from.size(), b - a - from.size())), fs::canonical(shipped))
        << "not the shipped model: " << r.out;
    const size_t f = r.out.find("feasible:");
    ASSERT_NE(f, std::string::npos) << r.out;
    const long long fm = std::stoll(r.out.substr(f + 9));

    const std::string rand_out = (dir / "rand.npz").string();
    const std::string rand_report = (dir / "rand.json").string();
    r = run_cli("solve '" + scene + "' --seeder rand --n 16 --seed 3 --workers 2 --max-iter 150 --time-budget-ms 0 --out '" + rand_out +
                "' --report '" + rand_report + "'");
    ASSERT_EQ(r.status, 0) << r.out;
    const nlohmann::json rr = nlohmann::json::parse(dgcs::read_file(rand_report));
    const long long fr = rr.at("n_feasible").get<long long>();
    c.model += fm;
    c.rand += fr;
    c.seeds += 16;
    per_scene += " " + std::to_string(fm) + "/" + std::to_string(fr);
  }
  fs::remove_all(dir);
  std::printf("  %s: feasible after projection, shipped model %lld vs Rand %lld of %lld seeds (per scene model/rand:%s)\n",
              task.c_str(), c.model, c.rand, c.seeds, per_scene.c_str());
  EXPECT_GT(c.model, c.rand) << "the shipped " << task << " model does not beat Rand on fresh scenes";
}

// `dgcs sample --rand-share F`: that share of the model's seeds, spread evenly, are `dgcs solve
// --seeder rand`'s seeds of the same index and --seed; the others are the model's as with F = 0.
// Without --rand-share the shipped model mixes at 0.5; a model given by --model does not mix.
TEST(ShippedModelCli, RandShareMixesInSolvesRandSeedsAtEvenlySpreadRows) {
  const fs::path dir = fs::temp_directory_path() / ("dgcs_mix_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto p = [&dir](const std::string& f) { return (dir / f).string(); };
  CliRun r = run_cli("scene new --task pick-place --seed 900001 --out '" + p("scene.json") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  auto seeds_of = [](const std::string& npz) { return dgcs::decode_npy(*dgcs::read_npz(npz).find("seeds")).values<double>(); };
  r = run_cli("sample --scene '" + p("scene.json") + "' --n 6 --seed 4 --device cpu --rand-share 0 --out '" + p("model.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("sample --scene '" + p("scene.json") + "' --n 6 --seed 4 --device cpu --rand-share 0.5 --out '" + p("mix.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("sample --scene '" + p("scene.json") + "' --n 6 --seed 4 --device cpu --out '" + p("default.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const fs::path shipped = fs::path(DGCS_SOURCE_DIR) / "models" / "pick-place.safetensors";
  r = run_cli("sample --model '" + shipped.string() + "' --scene '" + p("scene.json") + "' --n 6 --seed 4 --device cpu --out '" +
              p("given.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("solve '" + p("scene.json") + "' --seeder rand --n 6 --seed 4 --workers 0 --max-iter 1 --out '" + p("rand.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto model = seeds_of(p("model.npz")), mix = seeds_of(p("mix.npz")), rand = seeds_of(p("rand.npz"));
  ASSERT_EQ(model.size(), 6u * 28u);
  ASSERT_EQ(mix.size(), model.size());
  ASSERT_EQ(rand.size(), model.size());
  for (size_t i = 0; i < 6; ++i) {
    const auto& want = i % 2 ? rand : model;
    for (size_t k = 0; k < 28; ++k) EXPECT_EQ(mix[i * 28 + k], want[i * 28 + k]) << "row " << i << " column " << k;
  }
  EXPECT_NE(model, rand);
  // pick-place ships no Rand Data pool: its default is the 0.5 mix with Rand (measured best there)
  EXPECT_FALSE(fs::exists(fs::path(DGCS_SOURCE_DIR) / "models" / "pick-place-pool.npz"));
  EXPECT_EQ(seeds_of(p("default.npz")), mix) << "the shipped pick-place model's default is the 0.5 mix with Rand";
  // assembly ships one: its default is the model's mixed with the pool's at 0.5, the least violating
  // 6 of 100 (docs/projection-speed.md, section 5)
  const fs::path pool = fs::path(DGCS_SOURCE_DIR) / "models" / "assembly-pool.npz";
  ASSERT_TRUE(fs::is_regular_file(pool)) << pool << " is not in the repository";
  r = run_cli("scene new --task assembly --seed 900001 --out '" + p("asm.json") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("sample --scene '" + p("asm.json") + "' --n 6 --seed 4 --device cpu --out '" + p("asm-default.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("with Rand Data's (share 0.5) from"), std::string::npos) << r.out;
  r = run_cli("sample --scene '" + p("asm.json") + "' --n 6 --seed 4 --device cpu --rand-data-share 0.5 --data '" + pool.string() +
              "' --rank-from 100 --out '" + p("asm-explicit.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(seeds_of(p("asm-default.npz")), seeds_of(p("asm-explicit.npz"))) << "the shipped default is the ranked Rand Data mix";
  // --rank-from 0 turns the default's ranking off: the unranked mix
  r = run_cli("sample --scene '" + p("asm.json") + "' --n 6 --seed 4 --device cpu --rank-from 0 --out '" + p("asm-unranked.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("sample --scene '" + p("asm.json") + "' --n 6 --seed 4 --device cpu --rand-data-share 0.5 --data '" + pool.string() +
              "' --out '" + p("asm-mix.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(seeds_of(p("asm-unranked.npz")), seeds_of(p("asm-mix.npz")));
  EXPECT_NE(seeds_of(p("asm-unranked.npz")), seeds_of(p("asm-default.npz")));
  // a pool of another task (both 62 values) is refused, naming both
  r = run_cli("sample --scene '" + p("asm.json") + "' --n 6 --rand-data-share 0.5 --data '" +
              (fs::path(DGCS_SOURCE_DIR) / "models" / "handover-pool.npz").string() + "' --out '" + p("bad.npz") + "'");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("a Rand Data pool of task \"handover\", not the scene's \"assembly\""), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(p("bad.npz")));
  EXPECT_EQ(seeds_of(p("given.npz")), model) << "a model given by --model is not mixed by default";
  r = run_cli("sample --scene '" + p("scene.json") + "' --n 6 --rand-share 1.5 --out '" + p("bad.npz") + "'");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--rand-share"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(p("bad.npz")));
  fs::remove_all(dir);
}

// --rand-data-share F --data D: Rand Data's seed i (`dgcs solve --seeder rand-data`'s) at the mix's
// rows, no Rand then; --rank-from N: the n kept are the least violating of the N drawn and mixed,
// in that order (their violation no higher than the first n drawn); bad combinations refused.
TEST(ShippedModelCli, RandDataShareAndRankFrom) {
  const fs::path dir = fs::temp_directory_path() / ("dgcs_mixrd_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto p = [&dir](const std::string& f) { return (dir / f).string(); };
  CliRun r = run_cli("scene new --task pick-place --seed 900002 --out '" + p("scene.json") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  auto seeds_of = [](const std::string& npz) { return dgcs::decode_npy(*dgcs::read_npz(npz).find("seeds")).values<double>(); };
  // a pool of solutions: the feasible rows of a Rand solve
  r = run_cli("solve '" + p("scene.json") + "' --seeder rand --n 16 --seed 2 --workers 2 --out '" + p("pool.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("sample --scene '" + p("scene.json") + "' --n 6 --seed 4 --device cpu --rand-share 0 --out '" + p("model.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("sample --scene '" + p("scene.json") + "' --n 6 --seed 4 --device cpu --rand-data-share 0.5 --data '" + p("pool.npz") +
              "' --out '" + p("mixrd.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("solve '" + p("scene.json") + "' --seeder rand-data --data '" + p("pool.npz") +
              "' --n 6 --seed 4 --workers 0 --max-iter 1 --out '" + p("rd.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto model = seeds_of(p("model.npz")), mix = seeds_of(p("mixrd.npz")), rd = seeds_of(p("rd.npz"));
  ASSERT_EQ(mix.size(), 6u * 28u);
  for (size_t i = 0; i < 6; ++i)
    for (size_t k = 0; k < 28; ++k) EXPECT_EQ(mix[i * 28 + k], (i % 2 ? rd : model)[i * 28 + k]) << "row " << i << " column " << k;
  // ranked: 4 of 24 drawn
  r = run_cli("sample --scene '" + p("scene.json") + "' --n 4 --seed 4 --device cpu --rand-data-share 0.5 --data '" + p("pool.npz") +
              "' --rank-from 24 --out '" + p("ranked.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto ranked = seeds_of(p("ranked.npz"));
  ASSERT_EQ(ranked.size(), 4u * 28u);
  const auto npz = dgcs::read_npz(p("ranked.npz"));
  const auto report = nlohmann::json::parse(dgcs::decode_npy(*npz.find("summary")).bytes);
  EXPECT_EQ(report.at("rank_from"), 24) << report.dump();
  EXPECT_EQ(report.at("rand_data_share"), 0.5);
  EXPECT_EQ(report.at("rand_share"), 0.0);
  EXPECT_NE(ranked, std::vector<double>(mix.begin(), mix.begin() + 4 * 28)) << "ranking changed nothing";
  // lower summed squared violation than the first 4 unranked (the mix's first 4 are the same draws)
  const auto problem = dgcs::task_spec("pick-place").make_problem(dgcs::load_scene(p("scene.json")));
  auto violation = [&](const std::vector<double>& flat) {
    double s = 0;
    for (size_t i = 0; i < 4; ++i) s += dgcs::seed_violation_sq(*problem, std::vector<double>(flat.begin() + i * 28, flat.begin() + (i + 1) * 28));
    return s;
  };
  EXPECT_LT(violation(ranked), violation(mix));
  for (const std::string& bad : std::vector<std::string>{"--rand-data-share 0.5", "--data '" + p("pool.npz") + "'",
                                "--rand-data-share 0.5 --data '" + p("pool.npz") + "' --rand-share 0.5", "--rank-from 3",
                                "--min-distance 0.1"}) {
    r = run_cli("sample --scene '" + p("scene.json") + "' --n 4 " + bad + " --out '" + p("bad.npz") + "'");
    EXPECT_EQ(r.status, 2) << bad << ": " << r.out;
    EXPECT_FALSE(fs::exists(p("bad.npz")));
  }
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Tasks, ShippedModel, ::testing::ValuesIn(kShippedTasks),
                         [](const auto& info) {
                           std::string s = info.param;
                           for (char& ch : s)
                             if (ch == '-') ch = '_';
                           return s;
                         });

}  // namespace
