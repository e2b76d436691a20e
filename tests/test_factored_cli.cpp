// `dgcs train --model factored`, `dgcs sample` and `dgcs evaluate` through the real program
// (DGCS_CLI) for every task: a tiny dataset (easy preset), a few steps, the Table 1 metrics as JSON;
// refusals naming what is wrong.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_runner.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/nn/factored_checkpoint.h"

namespace {

namespace fs = std::filesystem;
using dgcs::test::CliRun;
using dgcs::test::run_cli;

const char* kTinyArch = " --encoder-channels 2 --feature-dim 4 --hidden 8 --z-dim 3 --batch 4 --critic-steps 1 --seed 2 --threads 1";

class FactoredCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("dgcs_factored_cli_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string p(const std::string& name) { return (dir_ / name).string(); }
  static fs::path dir_;
};
fs::path FactoredCli::dir_;

// The JSON object in a command's output (the first '{' to the end).
nlohmann::json json_of(const std::string& out) { return nlohmann::json::parse(out.substr(out.find('{'))); }

TEST_F(FactoredCli, EveryTaskTrainsSamplesAndEvaluates) {
  for (const std::string task : {"pick-place", "handover", "assembly"}) {
    const std::string data = p("data-" + task), model = p(task + ".safetensors");
    CliRun r = run_cli("dataset generate --task " + task + " --difficulty easy --out '" + data +
                       "' --problems 2 --solutions 2 --test-problems 2 --test-solutions 2 --shard-size 4 --workers 1 --progress log");
    ASSERT_EQ(r.status, 0) << r.out;
    r = run_cli("train --data '" + data + "' --model factored --beta 1 --betas " + (task == "pick-place" ? "q2=2" : "r_a=2") +
                " --out '" + model + "' --log '" + p(task + ".csv") + "' --steps 3 --eval-every 3 --eval-seeds 2" + kTinyArch);
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("factored model"), std::string::npos) << r.out;
    const dgcs::nn::FactoredCheckpoint ck = dgcs::nn::load_factored_checkpoint(model);
    EXPECT_EQ(ck.iteration, 3);
    EXPECT_EQ(ck.task, task);
    for (const auto& f : ck.model.factors) EXPECT_EQ(f.beta, f.variable == (task == "pick-place" ? "q2" : "r_a") ? 2.0 : 1.0) << f.variable;
    // sample reads the factored checkpoint
    const auto scenes = nlohmann::json::parse(dgcs::read_file(data + "/test/shard-00000.scenes.json"));
    dgcs::write_file_atomic(p(task + "-scene.json"), scenes.at(0).dump());
    r = run_cli("sample --model '" + model + "' --scene '" + p(task + "-scene.json") + "' --n 3 --out '" + p(task + "-s.npz") + "'");
    ASSERT_EQ(r.status, 0) << r.out;
    // model strip / info take a factored checkpoint: the networks and the step count kept, the
    // optimizer state dropped, the same seeds sampled
    const std::string stripped = p(task + "-stripped.safetensors");
    r = run_cli("model strip --in '" + model + "' --out '" + stripped + "'");
    ASSERT_EQ(r.status, 0) << r.out;
    const dgcs::nn::FactoredCheckpoint sk = dgcs::nn::load_factored_checkpoint(stripped);
    EXPECT_FALSE(sk.has_training_state);
    EXPECT_EQ(sk.iteration, 3);
    EXPECT_EQ(sk.generator, ck.generator);
    EXPECT_LT(fs::file_size(stripped) * 2, fs::file_size(model));
    r = run_cli("model info '" + stripped + "' --json");
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_EQ(json_of(r.out).at("model"), "factored") << r.out;
    EXPECT_EQ(json_of(r.out).at("iteration"), 3) << r.out;
    EXPECT_EQ(json_of(r.out).at("factors").size(), ck.model.factors.size()) << r.out;
    r = run_cli("sample --model '" + stripped + "' --scene '" + p(task + "-scene.json") + "' --n 3 --out '" + p(task + "-s2.npz") + "'");
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_EQ(dgcs::decode_npy(*dgcs::read_npz(p(task + "-s.npz")).find("seeds")).values<double>(),
              dgcs::decode_npy(*dgcs::read_npz(p(task + "-s2.npz")).find("seeds")).values<double>());
    // evaluate: the table as JSON, 2 test instances, 3 seeds each, projected
    r = run_cli("evaluate --model '" + model + "' --data '" + data + "' --json --test-instances 2 --n 3 --workers 1 --max-iter 20");
    ASSERT_EQ(r.status, 0) << r.out;
    const nlohmann::json j = json_of(r.out);
    EXPECT_EQ(j.at("task"), task);
    EXPECT_EQ(j.at("test_instances"), 2);
    ASSERT_EQ(j.at("instances").size(), 2u);
    const auto& m = j.at("mean");
    EXPECT_EQ(m.at("seeds"), 6);
    EXPECT_EQ(m.at("references"), 4);
    for (const char* k : {"error", "seed_precision", "seed_coverage", "success_rate", "mode_coverage", "reference_scale"}) {
      ASSERT_TRUE(m.at(k).is_number()) << task << " " << k << ": " << r.out;
      EXPECT_GE(m.at(k).get<double>(), 0.0) << k;
    }
    EXPECT_GT(m.at("error").get<double>(), 0.0);
    EXPECT_LE(m.at("success_rate").get<double>(), 1.0);
    EXPECT_GT(m.at("seed_precision").get<double>(), 0.0);  // untrained seeds are not the references
  }
}

TEST_F(FactoredCli, EvaluatesAJointModelAndRefusesBadInputs) {
  const std::string data = p("data-pick-place"), joint = p("joint.safetensors");
  if (!fs::exists(data)) {
    const CliRun g = run_cli("dataset generate --task pick-place --difficulty easy --out '" + data +
                             "' --problems 2 --solutions 2 --test-problems 2 --test-solutions 2 --shard-size 4 --workers 1 --progress log");
    ASSERT_EQ(g.status, 0) << g.out;
  }
  CliRun r = run_cli("train --data '" + data + "' --model joint --out '" + joint + "' --steps 2 --eval-every 0" + std::string(kTinyArch));
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("evaluate --model '" + joint + "' --data '" + data + "' --test-instances 1 --n 2 --no-project");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("joint model"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("mean"), std::string::npos) << r.out;
  // the Rand baseline through the same table
  r = run_cli("evaluate --seeder rand --data '" + data + "' --test-instances 1 --n 2 --json --no-project");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_GT(json_of(r.out).at("mean").at("seed_precision").get<double>(), 0.0) << r.out;
  // the batched projector: the JSON says which projected; Ipopt's limits and unknown names refused
  r = run_cli("evaluate --seeder rand --data '" + data + "' --test-instances 1 --n 4 --json --projector batched --workers 1");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(json_of(r.out).at("projector"), "batched") << r.out;
  EXPECT_TRUE(json_of(r.out).at("mean").at("success_rate").is_number()) << r.out;
  r = run_cli("evaluate --seeder rand --data '" + data + "' --n 2 --projector batched --max-iter 5");
  EXPECT_EQ(r.status, 2) << r.out;
  r = run_cli("evaluate --seeder rand --data '" + data + "' --n 2 --projector simplex");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("simplex"), std::string::npos) << r.out;
  r = run_cli("evaluate --seeder rand --data '" + data + "' --n 2 --no-project --projector batched");
  EXPECT_EQ(r.status, 2) << r.out;
  // Rand Data: the train split's solutions as seeds; on this dataset's two test instances they
  // are not the references, so the precision is positive; with --model refused
  r = run_cli("evaluate --seeder rand-data --data '" + data + "' --test-instances 1 --n 3 --json --no-project");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_GT(json_of(r.out).at("mean").at("seed_precision").get<double>(), 0.0) << r.out;
  r = run_cli("evaluate --seeder rand-data --model '" + joint + "' --data '" + data + "'");
  EXPECT_EQ(r.status, 2) << r.out;
  r = run_cli("evaluate --seeder rand --model '" + joint + "' --data '" + data + "'");
  EXPECT_EQ(r.status, 2) << r.out;
  // a model of another task
  if (fs::exists(p("handover.safetensors"))) {
    r = run_cli("evaluate --model '" + p("handover.safetensors") + "' --data '" + data + "' --n 2 --no-project");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("does not fit"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("handover"), std::string::npos) << r.out;
  }
  // not a checkpoint, a missing file, bad numbers
  dgcs::write_file_atomic(p("junk.safetensors"), "not a safetensors file");
  r = run_cli("evaluate --model '" + p("junk.safetensors") + "' --data '" + data + "'");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("not a usable dgcs checkpoint"), std::string::npos) << r.out;
  r = run_cli("evaluate --model '" + p("none.safetensors") + "' --data '" + data + "'");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("no such file"), std::string::npos) << r.out;
  r = run_cli("evaluate --model '" + joint + "' --data '" + data + "' --n 0");
  EXPECT_EQ(r.status, 2) << r.out;
  r = run_cli("evaluate --model '" + joint + "' --data '" + data + "' --no-project --workers 2");
  EXPECT_EQ(r.status, 2) << r.out;
  // --betas naming no variable of the task
  r = run_cli("train --data '" + data + "' --model factored --betas r_a=1 --out '" + p("x.safetensors") + "' --steps 1" + kTinyArch);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("'r_a' is not a variable of pick-place"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(p("x.safetensors")));
  // resuming a factored run into a joint --out (and back) is refused
  r = run_cli("train --data '" + data + "' --model factored --out '" + joint + "' --steps 3" + std::string(kTinyArch));
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("not a factored dgcs checkpoint"), std::string::npos) << r.out;
}

// --order: Pick-and-Place with the pick configuration before the grasp. The checkpoint records the
// order with the parents its blocks need; sample and evaluate read it; resuming with another order,
// an order that misses, repeats or misnames a variable, and --order with the joint model are
// refused, naming what is wrong.
TEST_F(FactoredCli, TrainsAnotherSamplingOrderAndRefusesBrokenOnes) {
  const std::string data = p("data-pick-place"), model = p("order.safetensors");
  if (!fs::exists(data)) {
    const CliRun g = run_cli("dataset generate --task pick-place --difficulty easy --out '" + data +
                             "' --problems 2 --solutions 2 --test-problems 2 --test-solutions 2 --shard-size 4 --workers 1 --progress log");
    ASSERT_EQ(g.status, 0) << g.out;
  }
  CliRun r = run_cli("train --data '" + data + "' --model factored --order p,q1,t,q2 --beta 1 --out '" + model +
                     "' --steps 2 --eval-every 0" + std::string(kTinyArch));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("factor t     | q1"), std::string::npos) << r.out;
  const dgcs::nn::FactoredCheckpoint ck = dgcs::nn::load_factored_checkpoint(model);
  ASSERT_EQ(ck.model.factors.size(), 4u);
  EXPECT_EQ(ck.model.factors[1].variable, "q1");
  EXPECT_TRUE(ck.model.factors[1].parents.empty());
  EXPECT_EQ(ck.model.factors[2].variable, "t");
  EXPECT_EQ(ck.model.factors[2].parents, (std::vector<std::string>{"q1"}));
  // resumed with the same order; another order (the task's own) refused
  r = run_cli("train --data '" + data + "' --model factored --order p,q1,t,q2 --beta 1 --out '" + model +
              "' --steps 3 --eval-every 0" + std::string(kTinyArch));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(dgcs::nn::load_factored_checkpoint(model).iteration, 3);
  r = run_cli("train --data '" + data + "' --model factored --beta 1 --out '" + model + "' --steps 4 --eval-every 0" + std::string(kTinyArch));
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("the checkpoint's is p, q1, t|q1, q2|t,p, this run's p, t|p, q1|t, q2|t,p"), std::string::npos) << r.out;
  EXPECT_EQ(dgcs::nn::load_factored_checkpoint(model).iteration, 3);
  // sample and evaluate read the recorded order
  const auto scenes = nlohmann::json::parse(dgcs::read_file(data + "/test/shard-00000.scenes.json"));
  dgcs::write_file_atomic(p("order-scene.json"), scenes.at(0).dump());
  r = run_cli("sample --model '" + model + "' --scene '" + p("order-scene.json") + "' --n 3 --out '" + p("order-s.npz") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = run_cli("evaluate --model '" + model + "' --data '" + data + "' --json --test-instances 1 --n 2 --no-project");
  ASSERT_EQ(r.status, 0) << r.out;
  // any permutation is a valid graph once the parents follow the blocks; broken: a missing
  // variable, an unknown one, one twice, an empty entry
  for (const std::string& bad : {std::string("p,t,q1"), std::string("p,t,q1,q3"), std::string("p,t,t,q1,q2"), std::string("p,,t,q1,q2")}) {
    const std::string out = p("bad.safetensors");
    r = run_cli("train --data '" + data + "' --model factored --order " + bad + " --out '" + out + "' --steps 1" + std::string(kTinyArch));
    EXPECT_EQ(r.status, 2) << bad << ": " << r.out;
    EXPECT_NE(r.out.find("--order: sampling order"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(out));
  }
  r = run_cli("train --data '" + data + "' --model joint --order p,q1,t,q2 --out '" + p("bad.safetensors") + "' --steps 1" + std::string(kTinyArch));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--order (the factors' sampling order) goes with --model factored"), std::string::npos) << r.out;
}

}  // namespace
