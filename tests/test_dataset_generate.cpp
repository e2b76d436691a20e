// `dgcs dataset generate / inspect` end to end, through the real program (DGCS_CLI):
// a small dataset, resume after SIGKILL mid-way (bytes equal an uninterrupted run, and a run with
// another worker count), refusal of other arguments, detection and regeneration of a corrupted
// shard, numpy.load of the files, and a 2-rank MPI run equal to the 1-process run. The runs take
// every parallel path (child per instance, pool per instance, in-process): the same bytes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "dgcs/dataset/dataset.h"
#include "dgcs/error.h"
#include "dgcs/io/npy.h"
#include "dgcs/problem/problem.h"
#include "dgcs/projection/batched.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// 3 train shards of 2 instances (2 solutions each) and 1 test shard of 1 instance (3 solutions).
const std::vector<std::string> kSpec = {"--problems", "5", "--solutions", "2", "--test-problems", "1",
                                        "--test-solutions", "3", "--shard-size", "2", "--seed", "7"};

// Per process: ctest runs each test in its own process, possibly several at once (ctest -j).
fs::path process_dir() { return fs::path(DGCS_BINARY_DIR) / "test_dataset" / std::to_string(::getpid()); }

std::string work_dir(const std::string& name) {
  const fs::path p = process_dir() / name;
  fs::remove_all(p);
  fs::create_directories(p.parent_path());
  return p.string();
}

std::string quote(const std::string& s) { return "'" + s + "'"; }

// Runs a shell command; returns its exit status, *out its stdout + stderr.
int shell(const std::string& cmd, std::string* out = nullptr) {
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  std::string text;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) text.append(buf, n);
  const int st = ::pclose(p);
  if (out) *out = text;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
}

std::string generate_cmd(const std::string& dir, int workers, const std::vector<std::string>& spec = kSpec) {
  std::string cmd = quote(DGCS_CLI) + " dataset generate --out " + quote(dir) + " --workers " + std::to_string(workers);
  for (const auto& a : spec) cmd += " " + a;
  return cmd + " --progress log";
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The deterministic files of every shard (all but stats.json, which holds wall times).
void expect_same_dataset(const std::string& a, const std::string& b) {
  int compared = 0;
  for (const std::string split : {"train", "test"})
    for (const auto& e : fs::directory_iterator(fs::path(a) / split)) {
      const std::string name = e.path().filename().string();
      if (name.find(".stats.") != std::string::npos || name.find(".record.") != std::string::npos) continue;
      const fs::path other = fs::path(b) / split / name;
      ASSERT_TRUE(fs::exists(other)) << other;
      EXPECT_TRUE(slurp(e.path()) == slurp(other)) << "differs: " << split << "/" << name;
      ++compared;
    }
  EXPECT_EQ(compared, 4 * 3);  // 4 shards x (scenes.json, tau.npy, solutions.npz)
  const json ma = json::parse(slurp(fs::path(a) / "manifest.json")), mb = json::parse(slurp(fs::path(b) / "manifest.json"));
  EXPECT_EQ(ma.at("spec"), mb.at("spec"));
  EXPECT_TRUE(ma.at("complete").get<bool>());
  EXPECT_TRUE(mb.at("complete").get<bool>());
  EXPECT_EQ(ma.at("solutions"), mb.at("solutions"));
  EXPECT_EQ(ma.at("attempts"), mb.at("attempts"));
}

class DatasetCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ref_ = new std::string(work_dir("reference"));
    std::string out;
    ref_rc_ = shell(generate_cmd(*ref_, 1), &out);
    ref_log_ = new std::string(out);
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(process_dir(), ec);
    delete ref_;
    delete ref_log_;
  }
  void SetUp() override { ASSERT_EQ(ref_rc_, 0) << *ref_log_; }
  static std::string* ref_;
  static std::string* ref_log_;
  static int ref_rc_;
};
std::string* DatasetCli::ref_ = nullptr;
std::string* DatasetCli::ref_log_ = nullptr;
int DatasetCli::ref_rc_ = -1;

}  // namespace

TEST_F(DatasetCli, GeneratesAndInspects) {
  EXPECT_NE(ref_log_->find("shard train/00000 done"), std::string::npos) << *ref_log_;  // plain log lines, no tty
  std::string out;
  ASSERT_EQ(shell(quote(DGCS_CLI) + " dataset inspect --json " + quote(*ref_), &out), 0) << out;
  const json j = json::parse(out);
  EXPECT_EQ(j.at("train").at("instances"), 5);
  EXPECT_EQ(j.at("test").at("instances"), 1);
  EXPECT_LE(j.at("max_violation").get<double>(), 1e-6);
  EXPECT_EQ(j.at("checksums"), "ok");
  // Pick-and-place from good sequences succeeds mostly: the 2 solutions are found within the cap.
  EXPECT_GE(j.at("train").at("solutions").get<int>(), 8) << out;
  EXPECT_GE(j.at("train").at("mode_counts").size(), 1u);
  ASSERT_EQ(shell(quote(DGCS_CLI) + " dataset inspect " + quote(*ref_), &out), 0) << out;
  EXPECT_NE(out.find("per-mode counts"), std::string::npos) << out;
  // The manifest lists every shard with SHA-256 checksums.
  const json m = json::parse(slurp(fs::path(*ref_) / "manifest.json"));
  ASSERT_EQ(m.at("shards").size(), 4u);
  EXPECT_EQ(m.at("shards")[0].at("files").at("solutions.npz").at("sha256").get<std::string>().size(), 64u);
  // Run again, same arguments: nothing to do.
  ASSERT_EQ(shell(generate_cmd(*ref_, 1), &out), 0) << out;
  EXPECT_NE(out.find("4 already done, 0 made"), std::string::npos) << out;
}

TEST_F(DatasetCli, NumpyLoadsTheFiles) {
  if (shell("/usr/bin/python3 -c 'import numpy'") != 0) GTEST_SKIP() << "/usr/bin/python3 with numpy not found";
  const std::string script =
      "import numpy as np, json, sys\n"
      "d = sys.argv[1]\n"
      "z = np.load(d + '/train/shard-00000.solutions.npz')\n"
      "assert z['x'].dtype == np.float64 and z['x'].shape[1] == 28, z['x'].shape\n"
      "assert z['x'].shape[0] == z['instance'].shape[0] == z['mode'].shape[0]\n"
      "lay = json.loads(bytes(z['layout']).decode())\n"
      "assert sum(v['size'] for v in lay['variables']) == 28\n"
      "assert list(z['var_offsets']) == [v['offset'] for v in lay['variables']]\n"
      "t = np.load(d + '/train/shard-00000.tau.npy')\n"
      "assert t.dtype == np.float32 and t.shape == (2, 4, 64, 128), t.shape\n"
      "s = json.load(open(d + '/train/shard-00000.scenes.json'))\n"
      "assert len(s) == 2 and s[0]['task'] == 'pick-place'\n"
      "print('ok')\n";
  const std::string py = (fs::path(*ref_).parent_path() / "check.py").string();
  std::ofstream(py) << script;
  std::string out;
  EXPECT_EQ(shell("/usr/bin/python3 " + quote(py) + " " + quote(*ref_), &out), 0) << out;
}

TEST_F(DatasetCli, ResumesAfterSigkillToTheSameBytes) {
  const std::string dir = work_dir("killed");
  const std::string cmd = generate_cmd(dir, 2) + " > /dev/null 2>&1";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::setpgid(0, 0);  // its own process group: the kill reaches its projection workers too
    ::execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), (char*)nullptr);
    ::_exit(127);
  }
  const fs::path first = fs::path(dir) / "train" / "shard-00000.record.json";
  bool killed = false;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120)) {
    int st;
    if (::waitpid(pid, &st, WNOHANG) == pid) break;  // finished before we could kill it
    if (fs::exists(first)) {
      ::kill(-pid, SIGKILL);
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &st, 0);
      killed = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(killed) << "the generation finished before the first shard was seen";
  EXPECT_FALSE(json::parse(slurp(fs::path(dir) / "manifest.json")).at("complete").get<bool>());
  std::string out;
  ASSERT_NE(shell(quote(DGCS_CLI) + " dataset inspect " + quote(dir), &out), 0) << "an incomplete dataset must be refused";
  ASSERT_EQ(shell(generate_cmd(dir, 2), &out), 0) << out;
  EXPECT_NE(out.find("already done"), std::string::npos) << out;
  expect_same_dataset(*ref_, dir);  // workers 1 vs 2, interrupted vs not: the same bytes
}

TEST_F(DatasetCli, RefusesOtherArguments) {
  std::vector<std::string> spec = kSpec;
  spec[1] = "6";  // --problems 6
  std::string out;
  EXPECT_EQ(shell(generate_cmd(*ref_, 1, spec), &out), 1) << out;
  EXPECT_NE(out.find("other arguments"), std::string::npos) << out;
  EXPECT_NE(out.find("problems: 5 in the dataset, 6 now"), std::string::npos) << out;
  // A non-empty folder that is not a dataset is refused too.
  const std::string dir = work_dir("not_a_dataset");
  fs::create_directories(dir);
  std::ofstream(dir + "/something.txt") << "x";
  EXPECT_EQ(shell(generate_cmd(dir, 1), &out), 1) << out;
  EXPECT_NE(out.find("not empty"), std::string::npos) << out;
}

TEST_F(DatasetCli, CorruptedShardIsNamedRefusedAndRegenerated) {
  const std::string dir = work_dir("corrupt");
  fs::copy(*ref_, dir, fs::copy_options::recursive);
  const fs::path victim = fs::path(dir) / "train" / "shard-00001.solutions.npz";
  const auto size = fs::file_size(victim);
  fs::resize_file(victim, size / 2);  // truncated
  const fs::path flipped = fs::path(dir) / "test" / "shard-00000.tau.npy";
  {
    std::string b = slurp(flipped);
    b[b.size() / 2] ^= 1;  // one bit flipped, same size
    std::ofstream(flipped, std::ios::binary) << b;
  }
  std::string out;
  EXPECT_EQ(shell(quote(DGCS_CLI) + " dataset inspect " + quote(dir), &out), 1) << out;
  EXPECT_NE(out.find("shard-00001.solutions.npz"), std::string::npos) << out;
  EXPECT_NE(out.find("truncated"), std::string::npos) << out;
  const std::string v = dgcs::verify_shard(dir, "test", 0);
  EXPECT_NE(v.find("shard-00000.tau.npy: SHA-256 mismatch"), std::string::npos) << v;
  EXPECT_EQ(dgcs::verify_shard(dir, "train", 0), "");
  ASSERT_EQ(shell(generate_cmd(dir, 0), &out), 0) << out;  // --workers 0: the in-process path
  EXPECT_NE(out.find("shard train/1 is damaged, regenerating it"), std::string::npos) << out;
  EXPECT_NE(out.find("2 already done, 2 made, 2 regenerated"), std::string::npos) << out;
  expect_same_dataset(*ref_, dir);
  EXPECT_EQ(shell(quote(DGCS_CLI) + " dataset inspect " + quote(dir), &out), 0) << out;
}

TEST_F(DatasetCli, MpiTwoRanksEqualOneProcess) {
  if (!dgcs::dataset_mpi_built()) GTEST_SKIP() << "built without MPI (find_package(MPI) found none)";
  const std::string mpiexec = dgcs::dataset_mpiexec();
  if (mpiexec.empty() || !fs::exists(mpiexec)) GTEST_SKIP() << "no mpiexec at '" << mpiexec << "'";
  const std::string dir = work_dir("mpi");
  std::string out;
  ASSERT_EQ(shell(quote(mpiexec) + " --allow-run-as-root --oversubscribe -np 2 " + generate_cmd(dir, 1), &out), 0) << out;
  EXPECT_NE(out.find("[rank 1/2]"), std::string::npos) << out;
  EXPECT_NE(out.find("2 ranks"), std::string::npos) << out;
  expect_same_dataset(*ref_, dir);
  EXPECT_EQ(json::parse(slurp(fs::path(dir) / "manifest.json")).at("last_run_ranks"), 2);
}

// --part R/K without MPI: each part in a folder of its own (as on two machines) leaves an
// incomplete manifest and names what is missing; the second part's shards copied into the first
// folder and one run without --part complete the dataset (nothing made again) with the bytes of a
// single run. Bad parts and --part in a finished folder behave.
TEST_F(DatasetCli, PartsOnTwoMachinesEqualOneProcess) {
  const std::string a = work_dir("part0"), b = work_dir("part1");
  std::string out;
  ASSERT_EQ(shell(generate_cmd(a, 1) + " --part 0/2", &out), 0) << out;
  EXPECT_NE(out.find("part 0/2"), std::string::npos) << out;
  EXPECT_NE(out.find("2 shards of other parts not in this folder yet"), std::string::npos) << out;
  EXPECT_FALSE(json::parse(slurp(fs::path(a) / "manifest.json")).at("complete").get<bool>());
  ASSERT_EQ(shell(generate_cmd(b, 1) + " --part 1/2", &out), 0) << out;
  // shards 0 and 2 (train 0, train 2) are part 0's; 1 and 3 (train 1, test 0) part 1's
  EXPECT_TRUE(fs::exists(fs::path(a) / "train" / "shard-00002.tau.npy"));
  EXPECT_FALSE(fs::exists(fs::path(a) / "train" / "shard-00001.tau.npy"));
  EXPECT_TRUE(fs::exists(fs::path(b) / "test" / "shard-00000.tau.npy"));
  // part 1 made with another --seed: its shards pass their checksums but are not this dataset's
  const std::string c = work_dir("part1_seed8"), a2 = work_dir("part0_copy");
  std::vector<std::string> seed8 = kSpec;
  seed8.back() = "8";
  ASSERT_EQ(shell(generate_cmd(c, 1, seed8) + " --part 1/2", &out), 0) << out;
  fs::copy(a, a2, fs::copy_options::recursive);
  auto merge = [](const std::string& from, const std::string& into) {
    for (const std::string split : {"train", "test"}) {
      fs::create_directories(fs::path(into) / split);
      for (const auto& e : fs::directory_iterator(fs::path(from) / split))
        fs::copy_file(e.path(), fs::path(into) / split / e.path().filename(), fs::copy_options::skip_existing);
    }
  };
  merge(c, a2);
  ASSERT_EQ(shell(generate_cmd(a2, 1), &out), 0) << out;
  EXPECT_NE(out.find("made with other arguments"), std::string::npos) << out;
  EXPECT_NE(out.find("2 already done, 2 made, 2 regenerated"), std::string::npos) << out;
  expect_same_dataset(*ref_, a2);
  // part 1 of the same arguments: nothing to make
  merge(b, a);
  ASSERT_EQ(shell(generate_cmd(a, 1), &out), 0) << out;
  EXPECT_NE(out.find("4 already done, 0 made"), std::string::npos) << out;
  expect_same_dataset(*ref_, a);
  EXPECT_TRUE(json::parse(slurp(fs::path(a) / "manifest.json")).at("complete").get<bool>());
  // a part in a complete folder has nothing to do and says the dataset is complete
  ASSERT_EQ(shell(generate_cmd(a, 1) + " --part 1/2", &out), 0) << out;
  EXPECT_NE(out.find("every shard is here"), std::string::npos) << out;
  for (const char* bad : {"2/2", "0/0", "1", "a/2", "-1/2"}) {
    EXPECT_EQ(shell(generate_cmd(work_dir("part_bad"), 1) + " --part " + bad, &out), 2) << bad << ": " << out;
    EXPECT_NE(out.find("--part"), std::string::npos) << out;
  }
}

TEST_F(DatasetCli, CrashedInstanceProcessIsRedoneToTheSameBytes) {
  const std::string dir = work_dir("crash");
  std::string out;
  ASSERT_EQ(shell("DGCS_DATASET_TEST_CRASH=1 " + generate_cmd(dir, 2), &out), 0) << out;
  EXPECT_NE(out.find("instance 1 of train: its process died of signal 11; redoing it"), std::string::npos) << out;
  expect_same_dataset(*ref_, dir);
}

// --projector batched: every kept solution certified (inspect re-checks each), the projector in
// the manifest's spec (an Ipopt dataset's spec has no such key, as before the option), a resume
// with another projector refused naming it, and the same bytes from another worker count (the
// batched projector's result does not depend on its threads).
TEST_F(DatasetCli, BatchedProjectorIsCertifiedRecordedAndPartOfTheIdentity) {
  std::vector<std::string> spec = kSpec;
  spec.insert(spec.end(), {"--projector", "batched", "--max-attempts", "40"});
  const std::string dir = work_dir("batched"), dir2 = work_dir("batched_2workers");
  std::string out;
  ASSERT_EQ(shell(generate_cmd(dir, 1, spec), &out), 0) << out;
  ASSERT_EQ(shell(quote(DGCS_CLI) + " dataset inspect --json " + quote(dir), &out), 0) << out;
  const json j = json::parse(out);
  EXPECT_LE(j.at("max_violation").get<double>(), 1e-6);
  EXPECT_EQ(j.at("checksums"), "ok");
  EXPECT_GE(j.at("train").at("solutions").get<int>(), 5) << out;
  const json m = json::parse(slurp(fs::path(dir) / "manifest.json"));
  EXPECT_EQ(m.at("spec").at("projector"), "batched");
  EXPECT_FALSE(json::parse(slurp(fs::path(*ref_) / "manifest.json")).at("spec").contains("projector"));
  ASSERT_EQ(shell(generate_cmd(dir2, 2, spec), &out), 0) << out;
  expect_same_dataset(dir, dir2);
  std::vector<std::string> other = spec;
  other[other.size() - 3] = "hybrid";
  EXPECT_EQ(shell(generate_cmd(dir, 1, other), &out), 1) << out;
  EXPECT_NE(out.find("projector: \"batched\" in the dataset, \"hybrid\" now"), std::string::npos) << out;
  other[other.size() - 3] = "gradient-descent";
  EXPECT_EQ(shell(generate_cmd(work_dir("bad_projector"), 1, other), &out), 2) << out;
  EXPECT_NE(out.find("--projector"), std::string::npos) << out;
}

// --rounds: a shard's instances together, each round's attempts in one call of the batched
// projector on the process's threads: the same bytes as the instance-parallel run (attempts are
// taken in index order, and a seed's result does not depend on the call it is in).
TEST_F(DatasetCli, RoundsOverAShardGiveTheInstanceByInstanceBytes) {
  std::vector<std::string> spec = kSpec;
  spec.insert(spec.end(), {"--projector", "batched", "--max-attempts", "40"});
  const std::string dir = work_dir("by_instance"), rounds = work_dir("rounds"), rounds3 = work_dir("rounds_3threads");
  std::string out;
  ASSERT_EQ(shell(generate_cmd(dir, 2, spec), &out), 0) << out;
  ASSERT_EQ(shell(generate_cmd(rounds, 1, spec) + " --rounds", &out), 0) << out;
  expect_same_dataset(dir, rounds);
  ASSERT_EQ(shell(generate_cmd(rounds3, 3, spec) + " --rounds", &out), 0) << out;
  expect_same_dataset(dir, rounds3);
  // --rounds is how the dataset is made, not what it is: a rounds run resumes a plain one
  EXPECT_EQ(shell(generate_cmd(dir, 1, spec) + " --rounds", &out), 0) << out;
  EXPECT_NE(out.find("4 already done"), std::string::npos) << out;
  // with the Ipopt pool there are no rounds
  EXPECT_EQ(shell(generate_cmd(work_dir("rounds_ipopt"), 1) + " --rounds", &out), 2) << out;
  EXPECT_NE(out.find("--rounds goes with --projector batched or gpu"), std::string::npos) << out;
}

// --projector gpu where no GPU projector can run (no CUDA build, or no device: CI's machines):
// a clear error, exit 1, nothing written; --gpus only with it.
TEST_F(DatasetCli, GpuProjectorWithoutAGpuIsAClearError) {
  std::string out;
  const std::string dir = work_dir("gpu_without_gpu");
  std::vector<std::string> spec = kSpec;
  spec.insert(spec.end(), {"--projector", "gpu"});
  const int rc = shell(generate_cmd(dir, 1, spec), &out);
  if (rc == 0) GTEST_SKIP() << "a GPU projector ran here (tests/gpu covers it)";
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("--projector gpu"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(fs::path(dir) / "manifest.json")) << "nothing may be written";
  spec = kSpec;
  spec.insert(spec.end(), {"--projector", "batched", "--gpus", "1"});
  EXPECT_EQ(shell(generate_cmd(work_dir("gpus_without_gpu_projector"), 1, spec), &out), 2) << out;
  EXPECT_NE(out.find("--gpus goes with --projector gpu"), std::string::npos) << out;
}

// The library's "gpu" path with a projector supplied by the caller (here the CPU batched one, as a
// ManyInstanceProjector): the rounds run it, the spec records "gpu", and the solutions are the
// batched projector's (the same per-seed results); without a projector generate refuses "gpu".
TEST(DatasetGpuProjector, TheSuppliedProjectorRunsTheRounds) {
  const fs::path base = process_dir() / "lib_gpu";
  fs::remove_all(base);
  dgcs::DatasetSpec spec;
  spec.problems = 3;
  spec.solutions = 2;
  spec.test_problems = 1;
  spec.test_solutions = 2;
  spec.shard_size = 2;
  spec.seed = 11;
  spec.max_attempts = 40;
  spec.projector = "gpu";
  dgcs::DatasetRun run;
  run.out = (base / "none").string();
  run.quiet = true;
  EXPECT_THROW(dgcs::generate_dataset(spec, run), dgcs::Error);
  EXPECT_FALSE(fs::exists(base / "none" / "manifest.json"));
  long long calls = 0, seeds_seen = 0;
  run.out = (base / "gpu").string();
  run.gpu_projector = [&](const std::vector<const dgcs::Problem*>& problems, const std::vector<int>& instance,
                          const std::vector<std::vector<double>>& seeds) {
    ++calls;
    seeds_seen += (long long)seeds.size();
    std::vector<dgcs::ProjectionResult> out;
    for (size_t i = 0; i < seeds.size(); ++i)
      out.push_back(dgcs::project_batched(*problems.at(size_t(instance.at(i))), {seeds[i]}).at(0));
    return out;
  };
  const auto s = dgcs::generate_dataset(spec, run);
  EXPECT_GT(calls, 0);
  EXPECT_EQ(s.attempts <= seeds_seen, true);
  const json m = json::parse(slurp(base / "gpu" / "manifest.json"));
  EXPECT_TRUE(m.at("complete").get<bool>());
  EXPECT_EQ(m.at("spec").at("projector"), "gpu");
  // the same solutions as the batched projector's instance-by-instance run
  spec.projector = "batched";
  dgcs::DatasetRun plain;
  plain.out = (base / "batched").string();
  plain.quiet = true;
  plain.workers = 1;
  dgcs::generate_dataset(spec, plain);
  int compared = 0;
  for (const std::string split : {"train", "test"})
    for (const auto& e : fs::directory_iterator(base / "batched" / split)) {
      const std::string name = e.path().filename().string();
      if (name.find(".solutions.") == std::string::npos) continue;
      // every array but meta (which holds the spec, and so the projector's name)
      const dgcs::NpzFile za = dgcs::read_npz(e.path().string()), zb = dgcs::read_npz((base / "gpu" / split / name).string());
      ASSERT_EQ(za.names, zb.names) << split << "/" << name;
      for (size_t k = 0; k < za.names.size(); ++k) {
        if (za.names[k] == "meta") continue;
        EXPECT_TRUE(za.npy_bytes[k] == zb.npy_bytes[k]) << split << "/" << name << ": " << za.names[k];
      }
      EXPECT_TRUE(slurp(base / "batched" / split / (name.substr(0, name.find(".solutions.")) + ".tau.npy")) ==
                  slurp(base / "gpu" / split / (name.substr(0, name.find(".solutions.")) + ".tau.npy")));
      ++compared;
    }
  EXPECT_EQ(compared, 3);
}
