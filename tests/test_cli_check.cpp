// `dgcs fk`, `dgcs example` and `dgcs check` as a user runs them: outputs, exit codes, and
// errors that name what is wrong.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_runner.h"
#include "dgcs/io/atomic_file.h"

namespace {

namespace fs = std::filesystem;

using dgcs::test::CliRun;
using dgcs::test::run_cli;

class CliCheck : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("dgcs_cli_check_dir_" + std::to_string(getpid()));
    fs::create_directories(dir_);
    scene_ = (dir_ / "scene.json").string();
    x_ = (dir_ / "x.json").string();
    ASSERT_EQ(run_cli("example --out-scene '" + scene_ + "' --out-x '" + x_ + "'").status, 0);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // The example's variables with one value changed.
  std::string with_value(const std::string& var, int index, double value, const std::string& name) {
    auto j = nlohmann::json::parse(dgcs::read_file(x_));
    j["variables"][var][index] = value;
    const std::string path = (dir_ / name).string();
    dgcs::write_file_atomic(path, j.dump());
    return path;
  }
  fs::path dir_;
  std::string scene_, x_;
};

}  // namespace

TEST(CliFk, PrintsTheTcpPoseAsJson) {
  const CliRun r = run_cli("fk --q 0,-0.7853981634,0,-2.3561944902,0,1.5707963268,0.7853981634");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["position"][0].get<double>(), 0.3069, 1e-4);
  EXPECT_NEAR(j["position"][1].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(j["position"][2].get<double>(), 0.4869, 1e-4);
  // pointing down: a rotation by pi about x, w = 0
  EXPECT_NEAR(std::abs(j["quat_wxyz"][1].get<double>()), 1.0, 1e-9);
}

TEST(CliFk, RefusesBadJointLists) {
  EXPECT_EQ(run_cli("fk --q 0,1,2").status, 2);
  const CliRun r = run_cli("fk --q 0,0,0,x,0,0,0");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("--q[3]"), std::string::npos) << r.out;
  EXPECT_EQ(run_cli("fk").status, 2);
}

TEST_F(CliCheck, ExampleSolutionIsFeasible) {
  const CliRun r = run_cli("check '" + scene_ + "' '" + x_ + "'");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("FEASIBLE"), std::string::npos);
  EXPECT_NE(r.out.find("collision_pick"), std::string::npos);
  const CliRun j = run_cli("check '" + scene_ + "' '" + x_ + "' --json");
  ASSERT_EQ(j.status, 0);
  const auto rep = nlohmann::json::parse(j.out);
  EXPECT_TRUE(rep["feasible"].get<bool>());
  EXPECT_GT(rep["constraints"].size(), 20u);
}

TEST_F(CliCheck, InfeasibleValuesExitThreeAndNameTheConstraint) {
  const std::string bad = with_value("q1", 3, -2.0, "bad.json");
  const CliRun r = run_cli("check '" + scene_ + "' '" + bad + "'");
  EXPECT_EQ(r.status, 3) << r.out;
  EXPECT_NE(r.out.find("INFEASIBLE"), std::string::npos);
  EXPECT_NE(r.out.find("pick_position"), std::string::npos);
  const auto rep = nlohmann::json::parse(run_cli("check '" + scene_ + "' '" + bad + "' --json").out);
  EXPECT_FALSE(rep["feasible"].get<bool>());
  // a joint beyond its limit is a bound violation
  const std::string beyond = with_value("q2", 1, 2.5, "beyond.json");
  const CliRun b = run_cli("check '" + scene_ + "' '" + beyond + "' --all");
  EXPECT_EQ(b.status, 3);
  EXPECT_NE(b.out.find("bounds of q2"), std::string::npos);
}

TEST_F(CliCheck, MalformedVariablesAreRefusedByField) {
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string p = (dir_ / name).string();
    dgcs::write_file_atomic(p, text);
    return p;
  };
  auto j = nlohmann::json::parse(dgcs::read_file(x_));
  j["variables"]["q1"].erase(6);
  CliRun r = run_cli("check '" + scene_ + "' '" + write("short.json", j.dump()) + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("variables.q1"), std::string::npos) << r.out;
  j = nlohmann::json::parse(dgcs::read_file(x_));
  j["variables"]["q9"] = {1.0};
  r = run_cli("check '" + scene_ + "' '" + write("unknown.json", j.dump()) + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("variables.q9"), std::string::npos) << r.out;
  r = run_cli("check '" + scene_ + "' '" + write("trunc.json", dgcs::read_file(x_).substr(0, 40)) + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("not valid JSON"), std::string::npos) << r.out;
  r = run_cli("check '" + scene_ + "' '" + (dir_ / "missing.json").string() + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("missing.json"), std::string::npos) << r.out;
  EXPECT_EQ(run_cli("check '" + scene_ + "'").status, 2);
}

TEST_F(CliCheck, SolveOutputRowsAreCheckedAndDrawn) {
  const std::string npz = (dir_ / "s.npz").string(), png = (dir_ / "s.png").string();
  const CliRun s = run_cli("solve '" + scene_ + "' --n 4 --workers 0 --seed 3 --out '" + npz + "'");
  ASSERT_EQ(s.status, 0) << s.out;
  const CliRun c = run_cli("check '" + scene_ + "' '" + npz + "' --row 0");
  EXPECT_EQ(c.status, 0) << c.out;
  EXPECT_EQ(run_cli("check '" + scene_ + "' '" + npz + "' --row 99").status, 2);
  EXPECT_EQ(run_cli("check '" + scene_ + "' '" + x_ + "' --row 0").status, 2);
  const CliRun r = run_cli("render '" + scene_ + "' --solutions '" + npz + "' --max-solutions 2 --out '" + png + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const std::string bytes = dgcs::read_file(png);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
  EXPECT_EQ(run_cli("render '" + scene_ + "' --solutions '" + npz + "' --max-solutions 0 --out '" + png + "'").status, 2);
}
