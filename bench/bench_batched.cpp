// The batched projector (batched.h, on CPU threads) against the Ipopt pool on the same seeds
// (issue 15): certified projections per second, success per seed, the per-mode counts of the
// certified solutions (diversity), and the hybrid (batched, then Ipopt on what it leaves).
// A plain program, not a Google Benchmark.
//   bench_batched [--tasks pick-place,handover,assembly] [--difficulty easy,hard] [--scenes 5]
//                 [--seeds 32] [--workers 2] [--precision double|float] [--scene-dir DIR]
//                 [--json OUT.json]
// Scenes: TaskSpec::sample_scene(1 .. scenes, preset), cached as JSON in --scene-dir (the same
// folder as bench_pool_waste's); seeds rand_seeds(problem, reference_point, 0, seeds). Ipopt:
// its defaults with no wall-clock budget (as in the trials benchmark), `workers` processes;
// batched: `workers` threads. Both are certified by check_violation <= 1e-6.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/projection/batched.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/task.h"

namespace {

using Clock = std::chrono::steady_clock;

std::vector<std::string> split(const std::string& s, char c) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, c);)
    if (!t.empty()) out.push_back(t);
  return out;
}

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

struct Tally {
  int solves = 0, certified = 0;
  double wall_ms = 0, objective = 0;
  std::map<std::string, int> modes;
  std::map<std::string, int> paths;
  nlohmann::json to_json() const {
    return {{"solves", solves},
            {"certified", certified},
            {"success_per_seed", solves ? double(certified) / solves : 0.0},
            {"wall_ms", wall_ms},
            {"certified_per_s", wall_ms > 0 ? 1000.0 * certified / wall_ms : 0.0},
            {"mean_sq_distance_to_seed", certified ? objective / certified : 0.0},
            {"modes", modes},
            {"paths", paths}};
  }
};

// Total variation distance between two count maps (0: the same distribution, 1: disjoint).
double tv_distance(const std::map<std::string, int>& a, const std::map<std::string, int>& b) {
  double na = 0, nb = 0;
  for (const auto& [k, v] : a) na += v;
  for (const auto& [k, v] : b) nb += v;
  if (na == 0 || nb == 0) return 1;
  std::map<std::string, int> keys = a;
  for (const auto& [k, v] : b) keys[k] += 0;
  double d = 0;
  for (const auto& [k, v] : keys) {
    const double pa = a.count(k) ? a.at(k) / na : 0, pb = b.count(k) ? b.at(k) / nb : 0;
    d += std::fabs(pa - pb);
  }
  return d / 2;
}

}  // namespace

int main(int argc, char** argv) try {
  std::vector<std::string> tasks = {"pick-place", "handover", "assembly"}, presets = {"easy", "hard"};
  int scenes = 5, nseeds = 32, workers = 2;
  std::string json_out, scene_dir = "out/bench/pool_waste_scenes", precision = "double";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) throw dgcs::Error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--tasks") tasks = split(val(), ',');
    else if (a == "--difficulty") presets = split(val(), ',');
    else if (a == "--scenes") scenes = std::stoi(val());
    else if (a == "--seeds") nseeds = std::stoi(val());
    else if (a == "--workers") workers = std::stoi(val());
    else if (a == "--precision") precision = val();
    else if (a == "--scene-dir") scene_dir = val();
    else if (a == "--json") json_out = val();
    else throw dgcs::Error("unknown argument '" + a + "' (see the comment at the top of bench_batched.cpp)");
  }
  std::filesystem::create_directories(scene_dir);
  dgcs::HybridOptions h;
  h.batched.threads = workers;
  h.batched.precision = precision;
  h.ipopt.time_budget_ms = 0;
  h.pool.workers = workers;
  nlohmann::json report = {{"scenes", scenes}, {"seeds", nseeds}, {"workers", workers}, {"precision", precision},
                           {"ipopt_max_iter", h.ipopt.max_iter}, {"ipopt_stall_iterations", h.ipopt.stall_iterations},
                           {"batched_max_iter", h.batched.max_iter}};
  for (const auto& tname : tasks)
    for (const auto& pname : presets) {
      const dgcs::TaskSpec& task = dgcs::task_spec(tname);
      Tally ti, tb, th;
      int both = 0, only_ipopt = 0, only_batched = 0;
      for (int s = 1; s <= scenes; ++s) {
        const std::string path = scene_dir + "/" + tname + "_" + pname + "_" + std::to_string(s) + ".json";
        dgcs::Scene scene;
        if (std::filesystem::exists(path)) scene = dgcs::load_scene(path);
        else {
          scene = task.sample_scene(std::uint64_t(s), dgcs::parse_difficulty(pname));
          dgcs::save_scene(path, scene);
        }
        const auto problem = task.make_problem(scene);
        const auto seeds = dgcs::rand_seeds(*problem, task.reference_point(*problem), 0, nseeds);
        auto add = [&](Tally& t, const std::vector<dgcs::ProjectionResult>& res, double ms) {
          t.wall_ms += ms;
          for (const auto& r : res) {
            ++t.solves;
            if (!r.feasible) continue;
            ++t.certified;
            t.objective += r.objective;
            ++t.modes[task.mode_label(task.classify_mode(*problem, r.x.data()))];
          }
        };
        auto t0 = Clock::now();
        const auto ri = dgcs::project_all(*problem, seeds, h.ipopt, h.pool);
        add(ti, ri, ms_since(t0));
        t0 = Clock::now();
        const auto rb = dgcs::project_batched(*problem, seeds, h.batched);
        add(tb, rb, ms_since(t0));
        t0 = Clock::now();
        std::vector<dgcs::ProjectionPath> paths;
        const auto rh = dgcs::project_hybrid(*problem, seeds, h, &paths);
        add(th, rh, ms_since(t0));
        for (size_t i = 0; i < seeds.size(); ++i) {
          both += ri[i].feasible && rb[i].feasible;
          only_ipopt += ri[i].feasible && !rb[i].feasible;
          only_batched += !ri[i].feasible && rb[i].feasible;
          ++th.paths[std::string(dgcs::projection_path_name(paths[i])) + (rh[i].feasible ? " certified" : " failed")];
        }
        std::fprintf(stderr, "%s %s scene %d: ipopt %d, batched %d, hybrid %d certified of %zu\n", tname.c_str(),
                     pname.c_str(), s, int(std::count_if(ri.begin(), ri.end(), [](auto& r) { return r.feasible; })),
                     int(std::count_if(rb.begin(), rb.end(), [](auto& r) { return r.feasible; })),
                     int(std::count_if(rh.begin(), rh.end(), [](auto& r) { return r.feasible; })), seeds.size());
      }
      report["results"][tname][pname] = {
          {"ipopt", ti.to_json()},
          {"batched", tb.to_json()},
          {"hybrid", th.to_json()},
          {"seeds_certified_by_both", both},
          {"only_ipopt", only_ipopt},
          {"only_batched", only_batched},
          {"mode_tv_distance_batched_vs_ipopt", tv_distance(tb.modes, ti.modes)},
          {"speedup_certified_per_s_batched_vs_ipopt",
           ti.certified && tb.wall_ms > 0 ? (tb.certified / tb.wall_ms) / (ti.certified / ti.wall_ms) : 0.0},
          {"speedup_certified_per_s_hybrid_vs_ipopt",
           ti.certified && th.wall_ms > 0 ? (th.certified / th.wall_ms) / (ti.certified / ti.wall_ms) : 0.0}};
      std::fprintf(stderr, "%s %s: %s\n", tname.c_str(), pname.c_str(),
                   report["results"][tname][pname].dump().substr(0, 900).c_str());
    }
  const std::string text = report.dump(1) + "\n";
  if (!json_out.empty()) dgcs::write_file_atomic(json_out, text);
  else std::fputs(text.c_str(), stdout);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "bench_batched: %s\n", e.what());
  return 1;
}
