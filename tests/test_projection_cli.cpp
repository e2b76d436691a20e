// `dgcs solve` end to end: the hand-made scene, Rand then Rand Data seeds over 2 workers, the
// .npz and report written and readable; bad input refused with no file written.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tasks.h"
#include "fixtures.h"

using namespace dgcs;
namespace fs = std::filesystem;

namespace {

struct Dir {
  fs::path path = fs::temp_directory_path() / ("dgcs_solve_cli_" + std::to_string(::getpid()));
  Dir() { fs::create_directories(path); }
  ~Dir() { fs::remove_all(path); }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

int run_cli(const std::string& args, const std::string& log) {
  const std::string cmd = std::string("'") + DGCS_CLI + "' " + args + " > '" + log + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(ProjectionCli, SolveWritesNpzAndReportThenRandData) {
  Dir d;
  save_scene(d / "scene.json", test::hand_made_pick_place().scene);
  ASSERT_EQ(run_cli("solve " + (d / "scene.json") + " --n 6 --workers 2 --out " + (d / "s.npz") + " --report " +
                        (d / "r.json"),
                    d / "log"),
            0)
      << read_file(d / "log");
  const std::string log = read_file(d / "log");
  EXPECT_NE(log.find("feasible:"), std::string::npos) << log;
  const auto rep = nlohmann::json::parse(read_file(d / "r.json"));
  EXPECT_EQ(rep["n_seeds"], 6);
  EXPECT_EQ(rep["workers"], 2);
  for (const char* k : {"n_feasible", "success_rate", "median_ms", "p95_ms", "max_violation"})
    EXPECT_TRUE(rep.contains(k)) << k;
  const NpzFile z = read_npz(d / "s.npz");
  for (const char* k : {"seeds", "x", "feasible", "status", "iterations", "wall_ms", "max_violation", "layout"})
    EXPECT_NE(z.find(k), nullptr) << k;
  const NpyArray x = decode_npy(*z.find("x"));
  EXPECT_EQ(x.shape, (std::vector<std::size_t>{6, 28}));
  const auto layout = nlohmann::json::parse(decode_npy(*z.find("layout")).bytes);
  EXPECT_EQ(layout["variables"][2]["name"], "q1");
  EXPECT_EQ(layout["variables"][2]["offset"], 14);
  ASSERT_GT(rep["n_feasible"].get<int>(), 0) << "no feasible solution to seed Rand Data from";
  {
    ASSERT_EQ(run_cli("solve " + (d / "scene.json") + " --seeder rand-data --data " + (d / "s.npz") +
                          " --n 4 --workers 2 --out " + (d / "s2.npz"),
                      d / "log2"),
              0)
        << read_file(d / "log2");
    // solutions of this very scene, as seeds: all feasible at once
    EXPECT_EQ(decode_npy(*read_npz(d / "s2.npz").find("feasible")).values<std::uint8_t>(),
              (std::vector<std::uint8_t>{1, 1, 1, 1}));
  }
}

TEST(ProjectionCli, BadInputIsRefusedAndWritesNothing) {
  Dir d;
  save_scene(d / "scene.json", test::hand_made_pick_place().scene);
  const std::string out = d / "o.npz";
  EXPECT_EQ(run_cli("solve " + (d / "missing.json") + " --out " + out, d / "log"), 1);
  EXPECT_NE(read_file(d / "log").find("missing.json"), std::string::npos);
  EXPECT_EQ(run_cli("solve " + (d / "scene.json") + " --out " + out + " --seeder nope", d / "log"), 2);
  EXPECT_EQ(run_cli("solve " + (d / "scene.json") + " --out " + out + " --n -3", d / "log"), 2);
  EXPECT_EQ(run_cli("solve " + (d / "scene.json") + " --out " + out + " --seeder rand-data", d / "log"), 2);
  EXPECT_EQ(run_cli("solve " + (d / "scene.json") + " --out " + (d / "no/dir/o.npz"), d / "log"), 1);
  write_file_atomic(d / "bad.npz", "garbage");
  EXPECT_EQ(run_cli("solve " + (d / "scene.json") + " --out " + out + " --seeder rand-data --data " + (d / "bad.npz"),
                    d / "log"),
            1);
  EXPECT_NE(read_file(d / "log").find("npz"), std::string::npos);
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace

// --projector: batched and auto project and certify, the report says which path each took;
// an unknown name is refused naming the choices; gpu without a GPU is refused saying why.
TEST(ProjectionCli, ProjectorBatchedAndAuto) {
  Dir d;
  save_scene(d / "scene.json", test::hand_made_pick_place().scene);
  for (const std::string p : {"batched", "auto"}) {
    ASSERT_EQ(run_cli("solve " + (d / "scene.json") + " --n 6 --workers 2 --projector " + p + " --out " + (d / "s.npz") +
                          " --report " + (d / "r.json"),
                      d / "log"),
              0)
        << read_file(d / "log");
    const auto rep = nlohmann::json::parse(read_file(d / "r.json"));
    EXPECT_EQ(rep["projector"], p);
    int paths = 0;
    for (const auto& [k, v] : rep["path_counts"].items()) paths += v.get<int>();
    EXPECT_EQ(paths, 6) << rep["path_counts"].dump();
    if (p == "batched") {
      EXPECT_EQ(rep["path_counts"]["batched"], 6);
    }
    EXPECT_GT(rep["n_feasible"].get<int>(), 0);
    EXPECT_LE(rep["max_violation"].get<double>(), 1e-6);
  }
  EXPECT_EQ(run_cli("solve " + (d / "scene.json") + " --projector cuda --out " + (d / "t.npz"), d / "log"), 2);
  EXPECT_NE(read_file(d / "log").find("--projector must be ipopt, batched, gpu or auto"), std::string::npos)
      << read_file(d / "log");
  EXPECT_FALSE(fs::exists(d / "t.npz"));
  // gpu: projects where this build has CUDA and a device is present (GpuBatchedProjector.*
  // checks its report), else refuses saying why, writing nothing.
  const int rc = run_cli("solve " + (d / "scene.json") + " --n 4 --projector gpu --out " + (d / "g.npz"), d / "log");
  if (rc != 0) {
    EXPECT_EQ(rc, 1) << read_file(d / "log");
    const std::string log = read_file(d / "log");
    EXPECT_TRUE(log.find("--projector gpu: this dgcs was built without CUDA") != std::string::npos ||
                log.find("--projector gpu: no CUDA device") != std::string::npos)
        << log;
    EXPECT_FALSE(fs::exists(d / "g.npz"));
  }
}

// --stop-after K: the call returns once K seeds projected feasibly; the report has the time to the
// first feasible result and the cancelled count, the npz every seed (the cancelled ones as seeds,
// not feasible); refused with a batched projector and without --project in `dgcs sample`.
TEST(ProjectionCli, StopAfterReturnsAtTheFirstFeasibleAndTimesIt) {
  Dir d;
  save_scene(d / "scene.json", test::hand_made_pick_place().scene);
  // Rand Data seeds from the hand-made solution itself: every seed projects feasibly at once
  ASSERT_EQ(run_cli("solve " + (d / "scene.json") + " --n 4 --workers 0 --time-budget-ms 0 --out " + (d / "s.npz"), d / "log"), 0)
      << read_file(d / "log");
  ASSERT_EQ(run_cli("solve " + (d / "scene.json") + " --seeder rand-data --data " + (d / "s.npz") +
                        " --n 40 --workers 2 --stop-after 1 --out " + (d / "s2.npz") + " --report " + (d / "r.json"),
                    d / "log"),
            0)
      << read_file(d / "log");
  const auto rep = nlohmann::json::parse(read_file(d / "r.json"));
  EXPECT_EQ(rep["stop_after"], 1);
  EXPECT_GE(rep["n_feasible"].get<int>(), 1);
  EXPECT_LE(rep["n_feasible"].get<int>(), 2);  // one poll round of the 2 workers may bring two
  EXPECT_EQ(rep["cancelled"].get<int>() + rep["n_feasible"].get<int>(), 40) << rep.dump();
  EXPECT_EQ(rep["status_counts"]["Cancelled"], rep["cancelled"]);
  EXPECT_GT(rep["first_feasible_ms"].get<double>(), 0);
  EXPECT_LE(rep["first_feasible_ms"].get<double>(), 1000 * rep["wall_s"].get<double>());
  EXPECT_NE(read_file(d / "log").find("first feasible result after"), std::string::npos) << read_file(d / "log");
  EXPECT_EQ(decode_npy(*read_npz(d / "s2.npz").find("feasible")).shape, (std::vector<std::size_t>{40}));

  EXPECT_EQ(run_cli("solve " + (d / "scene.json") + " --n 4 --projector batched --stop-after 1 --out " + (d / "o.npz"),
                    d / "log"),
            2);
  EXPECT_NE(read_file(d / "log").find("--stop-after goes with --projector ipopt, gpu or auto"), std::string::npos);

  // the hybrid (auto on a GPU-less machine: batched on the CPU, then Ipopt): every seed here is
  // certified by the batched half, so with --stop-after 1 the pool does not run and the rest of the
  // seeds is cancelled; first_feasible_ms is the batched half's time
  ASSERT_EQ(run_cli("solve " + (d / "scene.json") + " --seeder rand-data --data " + (d / "s.npz") +
                        " --n 12 --workers 2 --projector auto --stop-after 1 --out " + (d / "s3.npz") + " --report " + (d / "r3.json"),
                    d / "log"),
            0)
      << read_file(d / "log");
  const auto rep3 = nlohmann::json::parse(read_file(d / "r3.json"));
  EXPECT_EQ(rep3["n_feasible"].get<int>(), 12) << rep3.dump();  // the batched projector's results come together
  EXPECT_EQ(rep3["cancelled"].get<int>(), 0) << rep3.dump();
  EXPECT_GT(rep3["first_feasible_ms"].get<double>(), 0);
  EXPECT_EQ(run_cli("solve " + (d / "scene.json") + " --n 4 --stop-after 0 --out " + (d / "o.npz"), d / "log"), 2);
  EXPECT_FALSE(fs::exists(d / "o.npz"));
}

// --rank-from N: the seeds projected are rank_seeds over the N drawn (the same seeds the library
// gives), so their squared violation is lower than the first n drawn; --min-distance without
// --rank-from, and N < n, refused.
TEST(ProjectionCli, RankFromProjectsTheLeastViolatingOfTheDrawn) {
  Dir d;
  const auto hm = test::hand_made_pick_place();
  save_scene(d / "scene.json", hm.scene);
  ASSERT_EQ(run_cli("solve " + (d / "scene.json") + " --n 4 --rank-from 40 --workers 0 --max-iter 5 --out " + (d / "r.npz") +
                        " --report " + (d / "r.json"),
                    d / "log"),
            0)
      << read_file(d / "log");
  const std::unique_ptr<Problem> P = task_spec("pick-place").make_problem(hm.scene);
  const auto drawn = rand_seeds(*P, task_spec("pick-place").reference_point(*P), 0, 40);
  const auto want = rank_seeds(*P, drawn, 4, 0.05);
  const std::vector<double> got = decode_npy(*read_npz(d / "r.npz").find("seeds")).values<double>();
  ASSERT_EQ(got.size(), 4u * 28u);
  double ranked = 0, first = 0;
  for (std::size_t i = 0; i < 4; ++i) {
    for (std::size_t k = 0; k < 28; ++k) EXPECT_DOUBLE_EQ(got[i * 28 + k], want[i][k]) << i << " " << k;
    ranked += seed_violation_sq(*P, want[i]);
    first += seed_violation_sq(*P, drawn[i]);
  }
  EXPECT_LT(ranked, first);
  EXPECT_EQ(nlohmann::json::parse(read_file(d / "r.json"))["rank_from"], 40);
  EXPECT_EQ(run_cli("solve " + (d / "scene.json") + " --n 4 --rank-from 3 --out " + (d / "x.npz"), d / "log"), 2);
  EXPECT_NE(read_file(d / "log").find("at least --n (4)"), std::string::npos) << read_file(d / "log");
  EXPECT_EQ(run_cli("solve " + (d / "scene.json") + " --n 4 --min-distance 0.1 --out " + (d / "x.npz"), d / "log"), 2);
  EXPECT_NE(read_file(d / "log").find("--min-distance goes with --rank-from"), std::string::npos);
  EXPECT_FALSE(fs::exists(d / "x.npz"));
}
