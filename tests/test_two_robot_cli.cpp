// The two-robot tasks through the real program (DGCS_CLI), as a user runs them: a scene of each
// task, its picture, Rand seeds projected by `dgcs solve`, a kept solution checked feasible by
// `dgcs check` (exit 0) and drawn by `dgcs render --solutions`, and a small dataset whose
// `inspect` re-evaluates every solution and counts them per mode.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_runner.h"
#include "dgcs/io/atomic_file.h"

namespace {

namespace fs = std::filesystem;
using dgcs::test::run_cli;

std::string temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("dgcs_two_robot_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

class TwoRobotCli : public ::testing::TestWithParam<std::string> {};

TEST_P(TwoRobotCli, SceneSolveCheckRender) {
  const std::string task = GetParam(), dir = temp_dir(task);
  const std::string scene = dir + "/s.json", sol = dir + "/s.npz", rep = dir + "/r.json";
  auto r = run_cli("scene new --task " + task + " --seed 4 --difficulty easy --out '" + scene + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find(task + " seed 4 (easy), 2 robots (mobile)"), std::string::npos) << r.out;
  r = run_cli("scene validate '" + scene + "'");
  EXPECT_EQ(r.status, 0) << r.out;
  r = run_cli("render '" + scene + "' --out '" + dir + "/s.png' --tau-out '" + dir + "/tau.npy'");
  EXPECT_EQ(r.status, 0) << r.out;
  // no wall-clock budget: the result does not depend on the machine's load
  r = run_cli("solve '" + scene + "' --seeder rand --n 8 --seed 2 --workers 2 --time-budget-ms 0 --out '" + sol +
              "' --report '" + rep + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto report = nlohmann::json::parse(dgcs::read_file(rep));
  EXPECT_EQ(report.at("n_seeds").get<int>(), 8);
  ASSERT_GE(report.at("n_feasible").get<int>(), 1) << r.out;
  EXPECT_LE(report.at("max_violation").get<double>(), 1e-6);
  r = run_cli("check '" + scene + "' '" + sol + "' --row 0");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("base_base"), std::string::npos) << "the bases' block is listed\n" << r.out;
  r = run_cli("render '" + scene + "' --solutions '" + sol + "' --out '" + dir + "/sol.png'");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(fs::file_size(dir + "/sol.png") > fs::file_size(dir + "/s.png") / 2);
  // a Pick-and-Place solution is refused for a two-robot scene, naming a variable
  r = run_cli("example --out-scene '" + dir + "/pp.json' --out-x '" + dir + "/pp_x.json'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("check '" + scene + "' '" + dir + "/pp_x.json'");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("pp_x.json"), std::string::npos) << r.out;
  fs::remove_all(dir);
}

TEST_P(TwoRobotCli, DatasetGenerateAndInspect) {
  const std::string task = GetParam(), dir = temp_dir(task + "_ds") + "/ds";
  auto r = run_cli("dataset generate --task " + task + " --problems 2 --solutions 2 --test-problems 1 --test-solutions 2 "
                   "--workers 2 --quiet --out '" + dir + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("dataset inspect '" + dir + "' --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
  EXPECT_EQ(j.at("spec").at("task").get<std::string>(), task);
  const auto& train = j.at("train");
  EXPECT_EQ(train.at("instances").get<int>(), 2);
  EXPECT_GE(train.at("solutions").get<int>(), 2) << j.dump(1);
  // per-mode counts under the task's own labels ("A: ..." / "a: ...", not pick-place's)
  int counted = 0;
  for (const auto& [label, n] : train.at("mode_counts").items()) {
    EXPECT_EQ(label.find("unknown"), std::string::npos) << label;
    EXPECT_EQ(label.find("upright"), std::string::npos) << "a pick-place label: " << label;
    counted += n.get<int>();
  }
  EXPECT_EQ(counted, train.at("solutions").get<int>());
  fs::remove_all(fs::path(dir).parent_path());
}

// With one solution per instance, the instances must still aim at many modes: each instance's
// round-robin starts at a mode drawn from its scene seed (format version 2). Before, every
// instance aimed its first attempt at the first mode of its list.
TEST(TwoRobotDataset, OneSolutionPerInstanceStillSpreadsOverModes) {
  const std::string dir = temp_dir("spread") + "/ds";
  auto r = run_cli("dataset generate --task handover --problems 12 --solutions 1 --max-attempts 1 --test-problems 0 "
                   "--difficulty easy --workers 2 --quiet --out '" + dir + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("dataset inspect '" + dir + "' --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
  const auto& aimed = j.at("train").at("seed_mode_counts");
  EXPECT_GE(aimed.size(), 5u) << aimed.dump(1);  // 12 draws from ~30 modes: ~10 distinct expected
  // a dataset of the old format (another sequence) is not resumed
  const std::string m = dir + "/manifest.json";
  auto man = nlohmann::json::parse(dgcs::read_file(m));
  EXPECT_EQ(man.at("version").get<int>(), 6);
  man["version"] = 3;  // the problems and the hard preset before issue 12's rows and re-tune
  dgcs::write_file_atomic(m, man.dump(2));
  r = run_cli("dataset generate --task handover --problems 12 --solutions 1 --max-attempts 1 --test-problems 0 "
              "--difficulty easy --workers 2 --quiet --out '" + dir + "'");
  EXPECT_NE(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("format version 3"), std::string::npos) << r.out;
  fs::remove_all(fs::path(dir).parent_path());
}

INSTANTIATE_TEST_SUITE_P(Tasks, TwoRobotCli, ::testing::Values("handover", "assembly"));

}  // namespace
