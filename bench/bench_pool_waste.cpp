// What the CPU pool's two savings buy (issue 15): the early stop of hopeless solves
// (ProjectionOptions::stall_*) and the cached symbolic analysis of the LDL^T (libdgcs_hsl.so,
// DGCS_HSL_NO_CACHE=1 turns it off). A plain program, not a Google Benchmark.
//   bench_pool_waste [--tasks pick-place,handover,assembly] [--difficulty easy,hard] [--scenes 5]
//                    [--first-scene 1] [--seeds 32] [--workers 2] [--stall K:F:FLOOR]
//                    [--scene-dir DIR] [--json OUT.json] [--configs base,stall,nocache]
//                    [--traces TRACES.json]
// --configs: which configurations run (base always); --traces: base's inf_pr per iteration of
// every solve, with its outcome (for choosing a rule offline).
// The fixed set: scenes TaskSpec::sample_scene(s, preset) for s = first .. first + scenes - 1
// (cached as JSON in --scene-dir: kHard scenes cost projections to draw), seeds
// rand_seeds(problem, reference_point, 0, seeds). Per instance, interleaved so that every
// configuration sees the same machine load:
//   base     the defaults with stall_iterations = 0 (no early stop), inf_pr recorded;
//   stall    base + the rule --stall K:F:FLOOR (default: the projector's default rule);
//   nocache  base with DGCS_HSL_NO_CACHE=1 (what the symbolic cache buys: base vs nocache).
// Ipopt as in the trials benchmark and the datasets: no wall-clock budget, max_iter 150.
// Reports per task and preset: feasible, sum of per-solve wall ms, iterations (sum, p50, p95),
// solutions lost / gained by the rule; and, from base's recorded inf_pr, what other rules
// (K, F, FLOOR) would have cost and saved (a solve is lost when the rule fires before its last
// iteration and base found it feasible; iterations saved are those after the stop).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/task.h"

namespace {

std::vector<std::string> split(const std::string& s, char c) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, c);)
    if (!t.empty()) out.push_back(t);
  return out;
}

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size(), size_t(std::max(1.0, std::ceil(p * double(v.size()))))) - 1];
}

struct Rule {
  int K;
  double factor, floor;
};

// The iteration at which `rule` stops a solve with this inf_pr trace (the projector's test), or
// -1 when it never does.
int stop_iteration(const std::vector<double>& trace, const Rule& r) {
  std::vector<double> best;
  for (size_t k = 0; k < trace.size(); ++k) {
    const double prev = best.empty() ? trace[k] : best.back();
    best.push_back(std::isfinite(trace[k]) ? std::min(prev, trace[k]) : prev);
    const int kk = int(k);
    if (kk >= r.K && best[k] > r.factor * best[size_t(kk - r.K)] && !(trace[k] <= r.floor)) return kk;
  }
  return -1;
}

struct Tally {
  int solves = 0, feasible = 0, stopped = 0;
  double wall_ms = 0, pool_ms = 0;
  std::vector<double> iters;
  nlohmann::json to_json() const {
    double it = 0;
    for (double x : iters) it += x;
    return {{"solves", solves}, {"feasible", feasible}, {"stopped_early", stopped}, {"sum_solve_wall_ms", wall_ms},
            {"sum_pool_wall_ms", pool_ms}, {"iterations_sum", it}, {"iterations_p50", pct(iters, 0.5)},
            {"iterations_p95", pct(iters, 0.95)}};
  }
  void add(const std::vector<dgcs::ProjectionResult>& res, double pool_ms_) {
    pool_ms += pool_ms_;
    for (const auto& r : res) {
      ++solves;
      feasible += r.feasible;
      stopped += r.stopped_early;
      wall_ms += r.wall_ms;
      iters.push_back(r.iterations);
    }
  }
};

}  // namespace

int main(int argc, char** argv) try {
  std::vector<std::string> tasks = {"pick-place", "handover", "assembly"}, presets = {"easy", "hard"};
  int scenes = 5, first = 1, nseeds = 32, workers = 2;
  std::string json_out, traces_out, scene_dir = "out/bench/pool_waste_scenes";
  std::vector<std::string> configs = {"base", "stall", "nocache"};
  dgcs::ProjectionOptions def;
  Rule rule{30, 0.5, 1e-3};
  if (def.stall_iterations > 0) rule = {def.stall_iterations, def.stall_factor, def.stall_min_infeasibility};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) throw dgcs::Error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--tasks") tasks = split(val(), ',');
    else if (a == "--difficulty") presets = split(val(), ',');
    else if (a == "--scenes") scenes = std::stoi(val());
    else if (a == "--first-scene") first = std::stoi(val());
    else if (a == "--seeds") nseeds = std::stoi(val());
    else if (a == "--workers") workers = std::stoi(val());
    else if (a == "--scene-dir") scene_dir = val();
    else if (a == "--json") json_out = val();
    else if (a == "--traces") traces_out = val();
    else if (a == "--configs") configs = split(val(), ',');
    else if (a == "--stall") {
      const auto p = split(val(), ':');
      if (p.size() != 3) throw dgcs::Error("--stall wants K:FACTOR:FLOOR, e.g. 30:0.5:1e-3");
      rule = {std::stoi(p[0]), std::stod(p[1]), std::stod(p[2])};
    } else throw dgcs::Error("unknown argument '" + a + "' (see the comment at the top of bench_pool_waste.cpp)");
  }
  std::filesystem::create_directories(scene_dir);
  dgcs::ProjectionOptions base;
  base.time_budget_ms = 0;
  base.max_iter = 150;
  base.stall_iterations = 0;
  base.record_infeasibility = true;
  dgcs::ProjectionOptions stall = base;
  stall.record_infeasibility = false;
  stall.stall_iterations = rule.K;
  stall.stall_factor = rule.factor;
  stall.stall_min_infeasibility = rule.floor;
  dgcs::PoolOptions po;
  po.workers = workers;
  const std::vector<Rule> grid = [] {
    std::vector<Rule> g;
    for (int K : {10, 15, 20, 30, 40, 60})
      for (double f : {0.9, 0.5, 0.1})
        for (double fl : {1e-2, 1e-3, 1e-4}) g.push_back({K, f, fl});
    return g;
  }();
  nlohmann::json report = {{"rule", {{"K", rule.K}, {"factor", rule.factor}, {"floor", rule.floor}}},
                           {"scenes", scenes}, {"first_scene", first}, {"seeds", nseeds}, {"workers", workers},
                           {"max_iter", base.max_iter}};
  nlohmann::json trace_json = nlohmann::json::array();
  for (const auto& tname : tasks)
    for (const auto& pname : presets) {
      const dgcs::TaskSpec& task = dgcs::task_spec(tname);
      const dgcs::Difficulty diff = dgcs::parse_difficulty(pname);
      Tally tb, ts, tn;
      int lost = 0, gained = 0;
      std::vector<std::vector<double>> traces;
      std::vector<int> final_iter;
      std::vector<char> feas;
      for (int s = first; s < first + scenes; ++s) {
        const std::string path = scene_dir + "/" + tname + "_" + pname + "_" + std::to_string(s) + ".json";
        dgcs::Scene scene;
        if (std::filesystem::exists(path)) scene = dgcs::load_scene(path);
        else {
          scene = task.sample_scene(std::uint64_t(s), diff);
          dgcs::save_scene(path, scene);
        }
        const auto problem = task.make_problem(scene);
        const auto seeds = dgcs::rand_seeds(*problem, task.reference_point(*problem), 0, nseeds);
        dgcs::PoolStats st;
        auto has = [&](const char* c) { return std::find(configs.begin(), configs.end(), c) != configs.end(); };
        unsetenv("DGCS_HSL_NO_CACHE");
        const auto rb = dgcs::project_all(*problem, seeds, base, po, &st);
        tb.add(rb, st.wall_ms);
        std::vector<dgcs::ProjectionResult> rs = rb, rn = rb;
        if (has("stall")) {
          rs = dgcs::project_all(*problem, seeds, stall, po, &st);
          ts.add(rs, st.wall_ms);
        }
        if (has("nocache")) {
          setenv("DGCS_HSL_NO_CACHE", "1", 1);
          rn = dgcs::project_all(*problem, seeds, base, po, &st);
          unsetenv("DGCS_HSL_NO_CACHE");
          tn.add(rn, st.wall_ms);
        }
        for (size_t i = 0; i < rb.size(); ++i)
          trace_json.push_back({{"task", tname}, {"preset", pname}, {"scene", s}, {"seed", i}, {"feasible", rb[i].feasible},
                                {"iterations", rb[i].iterations}, {"wall_ms", rb[i].wall_ms}, {"inf_pr", rb[i].infeasibility}});
        for (size_t i = 0; i < rb.size(); ++i) {
          lost += rb[i].feasible && !rs[i].feasible;
          gained += !rb[i].feasible && rs[i].feasible;
          if (rb[i].feasible != rn[i].feasible || rb[i].x != rn[i].x)
            std::fprintf(stderr, "note: %s %s scene %d seed %zu: the cache changed the result\n", tname.c_str(),
                         pname.c_str(), s, i);
          traces.push_back(rb[i].infeasibility);
          final_iter.push_back(int(rb[i].infeasibility.size()) - 1);
          feas.push_back(rb[i].feasible);
        }
        std::fprintf(stderr, "%s %s scene %d: base %d/%zu feasible, stall %d/%zu\n", tname.c_str(), pname.c_str(), s,
                     int(std::count_if(rb.begin(), rb.end(), [](const auto& r) { return r.feasible; })), rb.size(),
                     int(std::count_if(rs.begin(), rs.end(), [](const auto& r) { return r.feasible; })), rs.size());
      }
      nlohmann::json sims = nlohmann::json::array();
      double total_iters = 0;
      for (const auto& t : traces) total_iters += double(t.size());
      for (const Rule& r : grid) {
        int l = 0, stopped = 0;
        double saved = 0;
        for (size_t i = 0; i < traces.size(); ++i) {
          const int k = stop_iteration(traces[i], r);
          if (k < 0 || k >= final_iter[i]) continue;
          ++stopped;
          l += feas[i];
          saved += double(final_iter[i] - k);
        }
        sims.push_back({{"K", r.K}, {"factor", r.factor}, {"floor", r.floor}, {"lost", l}, {"stopped", stopped},
                        {"iterations_saved_fraction", total_iters > 0 ? saved / total_iters : 0.0}});
      }
      report["results"][tname][pname] = {{"base", tb.to_json()}, {"stall", ts.to_json()}, {"nocache", tn.to_json()},
                                         {"lost_by_stall", lost}, {"gained_by_stall", gained},
                                         {"rules_simulated_on_base", sims}};
      std::fprintf(stderr, "%s %s: %s\n", tname.c_str(), pname.c_str(),
                   report["results"][tname][pname].dump().substr(0, 600).c_str());
    }
  if (!traces_out.empty()) dgcs::write_file_atomic(traces_out, trace_json.dump() + "\n");
  const std::string text = report.dump(1) + "\n";
  if (!json_out.empty()) dgcs::write_file_atomic(json_out, text);
  else std::fputs(text.c_str(), stdout);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "bench_pool_waste: %s\n", e.what());
  return 1;
}
