// The batched projector (batched.h, on CPU threads; batched_projector_gpu.h, on the GPU) against
// the Ipopt pool on the same seeds (issue 15): certified projections per second, success per
// seed, the per-mode counts of the certified solutions (diversity), and the hybrids (batched,
// then Ipopt on what it leaves; on the CPU and on the GPU). A plain program, not a Google Benchmark.
//   bench_batched [--tasks pick-place,handover,assembly] [--difficulty easy,hard] [--scenes 5]
//                 [--seeds 32] [--workers 2] [--precision double|float] [--scene-dir DIR]
//                 [--gpu auto|on|off] [--gpu-precision double|float] [--no-ipopt]
//                 [--latency-seeds 1000] [--latency-reps 20] [--latency-kernels K1,K2] [--phases]
//                 [--latency-stop-after K]
//                 [--batched-max-iter K]
//                 [--batched-stall K] [--batched-seed-pull W] [--batched-pull-decay D]
//                 [--json OUT.json]
// --batched-max-iter / --batched-stall / --batched-seed-pull / --batched-pull-decay: the batched
// projectors' max_iter, stall_iterations, seed_pull, seed_pull_decay (BatchedOptions; defaults
// 100, 15, 1, 0.1). Each tally reports the iterations (p50, p95, max) of its
// certified and of its failed results.
// --gpu: the GPU projector and the GPU hybrid too (auto: where this build has CUDA and a device
// is present; on: required). The GPU's results are certified on the host by the same check,
// on `workers` host threads. --no-ipopt skips the Ipopt pool and both hybrids (quick runs).
// --latency-seeds L (with a GPU): per task, scene 1 of the first preset, L Rand seeds of one
// instance projected --latency-reps times on the GPU by each kernel (warp: auto's warps per
// problem; warp-w1, -w2, -w4, -w8: that many warps a problem, BatchedOptions::gpu_warps_per_problem;
// thread per problem; warp-lane-eval: the warp kernel with the evaluation's blocks dealt to the
// lanes; warp-serial-eval: with the evaluation on lane 0 alone; warp-scatter (-w1): auto's (one)
// warps with the assembly in the scatter form at every group size (kWarp gathers from 4 warps,
// so warp-scatter-w1 is warp-w1); after a warm-up call each): seeds
// to certified solutions, median and min ms, split into device (upload, kernel, copy back) and
// host certification; the CPU batched projector on the same seeds once. --latency-kernels: which
// of those run (default all but warp-scatter-w1). --latency-stop-after K: each warp kernel (kWarp: warp, warp-wN)
// once more with BatchedOptions::stop_after_converged K (the time to the first K converged, the
// rest cancelled). --latency-scenes S (with --latency-stop-after): that time per instance over
// scenes 1 .. S (median of the reps on each), its median and p95 over the scenes. --phases: one more call of
// each warp kernel with its phase clock on (GpuProjectTimes::phases): mean SM cycles per problem
// and each phase's share (evaluation, assembly, factorization, solves, activity, the rest).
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
#include <memory>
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
#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/batched_projector_gpu.h"
#include "dgcs/cuda/device.h"
#endif

namespace {

using Clock = std::chrono::steady_clock;

std::vector<std::string> split(const std::string& s, char c) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, c);)
    if (!t.empty()) out.push_back(t);
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

int count_certified(const std::vector<dgcs::ProjectionResult>& res) {
  return int(std::count_if(res.begin(), res.end(), [](const auto& r) { return r.feasible; }));
}

// Scene `index` of a preset, cached as JSON in scene_dir (sampled and saved the first time).
dgcs::Scene cached_scene(const std::string& scene_dir, const dgcs::TaskSpec& task, const std::string& tname,
                         const std::string& pname, int index) {
  const std::string path = scene_dir + "/" + tname + "_" + pname + "_" + std::to_string(index) + ".json";
  if (std::filesystem::exists(path)) return dgcs::load_scene(path);
  dgcs::Scene scene = task.sample_scene(std::uint64_t(index), dgcs::parse_difficulty(pname));
  dgcs::save_scene(path, scene);
  return scene;
}

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double quantile(std::vector<int> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(q * double(v.size())))];
}

struct Tally {
  int solves = 0, certified = 0;
  double wall_ms = 0, objective = 0;
  std::map<std::string, int> modes;
  std::map<std::string, int> paths;
  std::vector<int> iters_certified, iters_failed;  // iterations of each result, by outcome
  nlohmann::json iterations(const std::vector<int>& v) const {
    return {{"n", v.size()}, {"p50", quantile(v, 0.5)}, {"p95", quantile(v, 0.95)},
            {"max", v.empty() ? 0 : *std::max_element(v.begin(), v.end())}};
  }
  nlohmann::json to_json() const {
    return {{"solves", solves},
            {"iterations_certified", iterations(iters_certified)},
            {"iterations_failed", iterations(iters_failed)},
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
  std::string json_out, scene_dir = "out/bench/pool_waste_scenes", precision = "double", gpu_mode = "auto",
              gpu_precision = "double";
  bool ipopt = true;
  int latency_seeds = 0, latency_reps = 20, batched_max_iter = -1, batched_stall = -1;
  bool phases = false;
  std::string latency_kernels = "warp,warp-w1,warp-w2,warp-w4,warp-w8,thread,warp-lane-eval,warp-serial-eval,warp-scatter";
  int latency_stop_after = 0, latency_scenes = 1;
  double batched_pull = -1, batched_decay = -1;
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
    else if (a == "--gpu") gpu_mode = val();
    else if (a == "--gpu-precision") gpu_precision = val();
    else if (a == "--no-ipopt") ipopt = false;
    else if (a == "--batched-max-iter") batched_max_iter = std::stoi(val());
    else if (a == "--batched-stall") batched_stall = std::stoi(val());
    else if (a == "--batched-seed-pull") batched_pull = std::stod(val());
    else if (a == "--batched-pull-decay") batched_decay = std::stod(val());
    else if (a == "--latency-seeds") latency_seeds = std::stoi(val());
    else if (a == "--latency-reps") latency_reps = std::stoi(val());
    else if (a == "--phases") phases = true;
    else if (a == "--latency-kernels") latency_kernels = val();
    else if (a == "--latency-stop-after") latency_stop_after = std::stoi(val());
    else if (a == "--latency-scenes") latency_scenes = std::stoi(val());
    else throw dgcs::Error("unknown argument '" + a + "' (see the comment at the top of bench_batched.cpp)");
  }
  if (gpu_mode != "auto" && gpu_mode != "on" && gpu_mode != "off") throw dgcs::Error("--gpu must be auto, on or off");
#if defined(DGCS_WITH_CUDA)
  const bool gpu = gpu_mode == "on" || (gpu_mode == "auto" && dgcs::cuda::gpu_projector_available());
  if (gpu && !dgcs::cuda::gpu_projector_available()) throw dgcs::Error("--gpu on: no CUDA device (or no driver) here");
  const std::string gpu_name = gpu ? dgcs::cuda::cuda_device_name() : std::string();
#else
  if (gpu_mode == "on") throw dgcs::Error("--gpu on: this build has no CUDA");
  const bool gpu = false;
  const std::string gpu_name;
#endif
  std::filesystem::create_directories(scene_dir);
  dgcs::HybridOptions h;
  h.batched.threads = workers;
  h.batched.precision = precision;
  if (batched_max_iter >= 0) h.batched.max_iter = batched_max_iter;
  if (batched_stall >= 0) h.batched.stall_iterations = batched_stall;
  if (batched_pull >= 0) h.batched.seed_pull = batched_pull;
  if (batched_decay >= 0) h.batched.seed_pull_decay = batched_decay;
  h.ipopt.time_budget_ms = 0;
  h.pool.workers = workers;
  nlohmann::json report = {{"scenes", scenes}, {"seeds", nseeds}, {"workers", workers}, {"precision", precision},
                           {"ipopt_max_iter", h.ipopt.max_iter}, {"ipopt_stall_iterations", h.ipopt.stall_iterations},
                           {"batched_max_iter", h.batched.max_iter}, {"batched_stall_iterations", h.batched.stall_iterations},
                           {"batched_seed_pull", h.batched.seed_pull}, {"batched_seed_pull_decay", h.batched.seed_pull_decay}, {"gpu", gpu_name}, {"gpu_precision", gpu_precision},
                           {"ipopt_run", ipopt}};
  dgcs::HybridOptions hg = h;  // the GPU's: its precision; host threads = workers certify
  hg.batched.precision = gpu_precision;
  for (const auto& tname : tasks)
    for (const auto& pname : presets) {
      const dgcs::TaskSpec& task = dgcs::task_spec(tname);
      Tally ti, tb, th, tg, tgh;
      int both = 0, only_ipopt = 0, only_batched = 0, gpu_and_cpu = 0, only_gpu = 0, only_cpu = 0, gpu_ipopt_both = 0,
          gpu_only_vs_ipopt = 0, ipopt_only_vs_gpu = 0;
      double gpu_device_ms = 0, gpu_certify_ms = 0;
      for (int s = 1; s <= scenes; ++s) {
        const auto problem = task.make_problem(cached_scene(scene_dir, task, tname, pname, s));
        const auto seeds = dgcs::rand_seeds(*problem, task.reference_point(*problem), 0, nseeds);
        auto add = [&](Tally& t, const std::vector<dgcs::ProjectionResult>& res, double ms) {
          t.wall_ms += ms;
          for (const auto& r : res) {
            ++t.solves;
            (r.feasible ? t.iters_certified : t.iters_failed).push_back(r.iterations);
            if (!r.feasible) continue;
            ++t.certified;
            t.objective += r.objective;
            ++t.modes[task.mode_label(task.classify_mode(*problem, r.x.data()))];
          }
        };
        const std::vector<dgcs::ProjectionResult> none(seeds.size());
        auto t0 = Clock::now();
        const auto ri = ipopt ? dgcs::project_all(*problem, seeds, h.ipopt, h.pool) : none;
        if (ipopt) add(ti, ri, ms_since(t0));
        t0 = Clock::now();
        const auto rb = dgcs::project_batched(*problem, seeds, h.batched);
        add(tb, rb, ms_since(t0));
        std::vector<dgcs::ProjectionPath> paths, gpaths;
        std::vector<dgcs::ProjectionResult> rh = none, rg = none, rgh = none;
        if (ipopt) {
          t0 = Clock::now();
          rh = dgcs::project_hybrid(*problem, seeds, h, &paths);
          add(th, rh, ms_since(t0));
        }
#if defined(DGCS_WITH_CUDA)
        if (gpu) {
          // The first call of a process pays the CUDA context and (lazy loading) each kernel's
          // module: an untimed call on the first scene's very seeds first.
          if (s == 1) dgcs::cuda::project_batched(*problem, seeds, hg.batched);
          dgcs::cuda::GpuProjectTimes gt;
          t0 = Clock::now();
          rg = dgcs::cuda::project_batched(*problem, seeds, hg.batched, nullptr, &gt);
          add(tg, rg, ms_since(t0));
          gpu_device_ms += gt.device_ms;
          gpu_certify_ms += gt.certify_ms;
          if (ipopt) {
            t0 = Clock::now();
            rgh = dgcs::cuda::project_hybrid(*problem, seeds, hg, &gpaths);
            add(tgh, rgh, ms_since(t0));
          }
        }
#endif
        for (size_t i = 0; i < seeds.size(); ++i) {
          both += ri[i].feasible && rb[i].feasible;
          only_ipopt += ri[i].feasible && !rb[i].feasible;
          only_batched += !ri[i].feasible && rb[i].feasible;
          gpu_and_cpu += rg[i].feasible && rb[i].feasible;
          only_gpu += rg[i].feasible && !rb[i].feasible;
          only_cpu += !rg[i].feasible && rb[i].feasible;
          gpu_ipopt_both += rg[i].feasible && ri[i].feasible;
          gpu_only_vs_ipopt += rg[i].feasible && !ri[i].feasible;
          ipopt_only_vs_gpu += !rg[i].feasible && ri[i].feasible;
          if (ipopt)
            ++th.paths[std::string(dgcs::projection_path_name(paths[i])) + (rh[i].feasible ? " certified" : " failed")];
          if (gpu && ipopt) {
            std::string gp = dgcs::projection_path_name(gpaths[i]);
            if (gp.compare(0, 7, "batched") == 0) gp = "gpu" + gp.substr(7);
            ++tgh.paths[gp + (rgh[i].feasible ? " certified" : " failed")];
          }
        }
        std::fprintf(stderr, "%s %s scene %d: ipopt %d, batched %d, hybrid %d, gpu %d, gpu hybrid %d certified of %zu\n",
                     tname.c_str(), pname.c_str(), s, count_certified(ri), count_certified(rb), count_certified(rh),
                     count_certified(rg), count_certified(rgh), seeds.size());
      }
      auto speedup = [](const Tally& a, const Tally& b) {  // certified per second of a over b's
        return b.certified && a.wall_ms > 0 && b.wall_ms > 0 ? (a.certified / a.wall_ms) / (b.certified / b.wall_ms) : 0.0;
      };
      if (gpu) {
        report["results"][tname][pname]["gpu"] = tg.to_json();
        report["results"][tname][pname]["gpu"]["device_ms"] = gpu_device_ms;
        report["results"][tname][pname]["gpu"]["certify_ms"] = gpu_certify_ms;
        report["results"][tname][pname]["gpu_certified_and_cpu_batched_certified"] = gpu_and_cpu;
        report["results"][tname][pname]["only_gpu_vs_cpu_batched"] = only_gpu;
        report["results"][tname][pname]["only_cpu_batched_vs_gpu"] = only_cpu;
        report["results"][tname][pname]["speedup_certified_per_s_gpu_vs_cpu_batched"] = speedup(tg, tb);
        if (ipopt) {
          report["results"][tname][pname]["gpu_hybrid"] = tgh.to_json();
          report["results"][tname][pname]["gpu_and_ipopt_certified"] = gpu_ipopt_both;
          report["results"][tname][pname]["only_gpu_vs_ipopt"] = gpu_only_vs_ipopt;
          report["results"][tname][pname]["only_ipopt_vs_gpu"] = ipopt_only_vs_gpu;
          report["results"][tname][pname]["speedup_certified_per_s_gpu_vs_ipopt"] = speedup(tg, ti);
          report["results"][tname][pname]["speedup_certified_per_s_gpu_hybrid_vs_ipopt"] = speedup(tgh, ti);
          report["results"][tname][pname]["mode_tv_distance_gpu_vs_ipopt"] = tv_distance(tg.modes, ti.modes);
        }
      }
      auto& R = report["results"][tname][pname];
      R["batched"] = tb.to_json();
      if (ipopt) {
        R["ipopt"] = ti.to_json();
        R["hybrid"] = th.to_json();
        R["seeds_certified_by_both"] = both;
        R["only_ipopt"] = only_ipopt;
        R["only_batched"] = only_batched;
        R["mode_tv_distance_batched_vs_ipopt"] = tv_distance(tb.modes, ti.modes);
        R["speedup_certified_per_s_batched_vs_ipopt"] = speedup(tb, ti);
        R["speedup_certified_per_s_hybrid_vs_ipopt"] = speedup(th, ti);
      }
      std::fprintf(stderr, "%s %s: %s\n", tname.c_str(), pname.c_str(),
                   report["results"][tname][pname].dump().substr(0, 900).c_str());
    }
#if defined(DGCS_WITH_CUDA)
  // Latency: L seeds of one instance, seeds to certified solutions, on the GPU.
  if (gpu && latency_seeds > 0)
    for (const auto& tname : tasks) {
      const dgcs::TaskSpec& task = dgcs::task_spec(tname);
      const std::string pname = presets.empty() ? "easy" : presets[0];
      const auto problem = task.make_problem(cached_scene(scene_dir, task, tname, pname, 1));
      const auto seeds = dgcs::rand_seeds(*problem, task.reference_point(*problem), 1, latency_seeds);
      // Each kernel (batched_projector_gpu.h: GpuProjectKernel) on the same seeds, after a warm-up
      // call (module load, the arena): auto's for the kernel it picks, a forced one for the other.
      dgcs::cuda::GpuProjectTimes auto_times;
      dgcs::cuda::project_batched(*problem, seeds, hg.batched, nullptr, &auto_times);
      nlohmann::json per_kernel, first_over_scenes;
      struct KernelRun {
        const char* name;
        dgcs::cuda::GpuProjectKernel kernel;
        int warps;  // BatchedOptions::gpu_warps_per_problem (0: auto)
      };
      using GK = dgcs::cuda::GpuProjectKernel;
      const std::vector<KernelRun> kernel_runs{
          {"warp", GK::kWarp, 0},     {"warp-w1", GK::kWarp, 1},          {"warp-w2", GK::kWarp, 2},
          {"warp-w4", GK::kWarp, 4},  {"warp-w8", GK::kWarp, 8},          {"thread", GK::kThread, 0},
          {"warp-lane-eval", GK::kWarpLaneEval, 0}, {"warp-serial-eval", GK::kWarpSerialEval, 0},
          {"warp-scatter", GK::kWarpScatterAssembly, 0}, {"warp-scatter-w1", GK::kWarpScatterAssembly, 1}};
      auto asked = [&](const char* kname) {
        return ("," + latency_kernels + ",").find("," + std::string(kname) + ",") != std::string::npos;
      };
      for (const auto& [kname, kernel, warps] : kernel_runs) {
        if (!asked(kname)) continue;
        dgcs::BatchedOptions ko = hg.batched;
        ko.gpu_warps_per_problem = warps;
        dgcs::cuda::project_batched(*problem, seeds, ko, nullptr, nullptr, kernel);  // warm-up (module load)
        std::vector<double> total, device, certify;
        int cert = 0, ran_warps = 0;
        for (int r = 0; r < std::max(1, latency_reps); ++r) {
          dgcs::cuda::GpuProjectTimes gt;
          const auto t0 = Clock::now();
          const auto res = dgcs::cuda::project_batched(*problem, seeds, ko, nullptr, &gt, kernel);
          total.push_back(ms_since(t0));
          device.push_back(gt.device_ms);
          certify.push_back(gt.certify_ms);
          cert = count_certified(res);
          ran_warps = gt.warps_per_problem;
        }
        per_kernel[kname] = {{"gpu_certified", cert},
                             {"warps_per_problem", ran_warps},
                             {"gpu_ms_median", median(total)},
                             {"gpu_ms_min", *std::min_element(total.begin(), total.end())},
                             {"gpu_device_ms_median", median(device)},
                             {"gpu_certify_ms_median", median(certify)}};
        if (latency_stop_after > 0 && (kernel == GK::kWarp || kernel == GK::kWarpScatterAssembly)) {
          // the same seeds with the warp kernel's stop rule: the time to the first K converged
          dgcs::BatchedOptions so = ko;
          so.stop_after_converged = latency_stop_after;
          std::vector<double> stop_ms;
          int stop_cert = 0;
          for (int r = 0; r < std::max(1, latency_reps); ++r) {
            const auto t0 = Clock::now();
            const auto res = dgcs::cuda::project_batched(*problem, seeds, so, nullptr, nullptr, kernel);
            stop_ms.push_back(ms_since(t0));
            stop_cert = count_certified(res);
          }
          per_kernel[kname]["stop_after"] = {{"k", latency_stop_after},
                                             {"gpu_ms_median", median(stop_ms)},
                                             {"gpu_ms_min", *std::min_element(stop_ms.begin(), stop_ms.end())},
                                             {"gpu_certified", stop_cert}};
        }
        if (phases && std::string(kname) != "thread") {
          // One more call with the phase clock on (it slows the kernel a little): mean SM cycles
          // per problem in each phase and their shares of project_seed's cycles.
          dgcs::cuda::GpuProjectTimes gt;
          gt.phases = true;
          dgcs::cuda::project_batched(*problem, seeds, ko, nullptr, &gt, kernel);
          const double tot = std::max(1.0, gt.total_cycles);
          per_kernel[kname]["phases"] = {{"total_cycles_mean", gt.total_cycles},
                                         {"total_cycles_max", gt.max_total_cycles},
                                         {"eval", gt.eval_cycles / tot},
                                         {"assemble", gt.assemble_cycles / tot},
                                         {"factor", gt.factor_cycles / tot},
                                         {"solve", gt.solve_cycles / tot},
                                         {"active_bounds", gt.active_cycles / tot},
                                         {"rest", 1.0 - (gt.eval_cycles + gt.assemble_cycles + gt.factor_cycles +
                                                         gt.solve_cycles + gt.active_cycles) / tot}};
          if (!gt.block_cycles.empty()) {
            // the evaluation's cycles by block family (kWarp), shares of project_seed's cycles
            std::map<std::string, double> fam;
            fam["(before the first block)"] = gt.block_cycles[0] / tot;
            for (size_t b = 0; b < problem->blocks().size() && b + 1 < gt.block_cycles.size(); ++b)
              fam[problem->blocks()[b].family] += gt.block_cycles[b + 1] / tot;
            per_kernel[kname]["phases"]["eval_by_family"] = fam;
          }
        }
      }
      const auto t0 = Clock::now();
      const auto cpu = dgcs::project_batched(*problem, seeds, h.batched);
      const double cpu_ms = ms_since(t0);
      if (latency_stop_after > 0 && latency_scenes > 1) {
        // The time to the first K certified of an instance, over instances (scenes 1 .. S of the
        // preset, Rand seeds of each): per scene the median of the reps, then the median and p95
        // over scenes, for each warp kernel (kWarp) asked; the CPU batched projector's time for all
        // the seeds of each scene beside it.
        std::vector<std::unique_ptr<dgcs::Problem>> probs;
        std::vector<std::vector<std::vector<double>>> sseeds;
        for (int sc = 1; sc <= latency_scenes; ++sc) {
          probs.push_back(task.make_problem(cached_scene(scene_dir, task, tname, pname, sc)));
          sseeds.push_back(dgcs::rand_seeds(*probs.back(), task.reference_point(*probs.back()), 1, latency_seeds));
        }
        auto pct = [](std::vector<double> v, double q) {
          if (v.empty()) return 0.0;
          std::sort(v.begin(), v.end());
          return v[std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5))];
        };
        nlohmann::json over;
        for (const auto& [kname, kernel, warps] : kernel_runs) {
          if (kernel != GK::kWarp || !asked(kname)) continue;
          dgcs::BatchedOptions so = hg.batched;
          so.gpu_warps_per_problem = warps;
          so.stop_after_converged = latency_stop_after;
          std::vector<double> per_scene;
          int unsolved = 0, ran_warps = 0;
          for (size_t sc = 0; sc < probs.size(); ++sc) {
            dgcs::cuda::project_batched(*probs[sc], sseeds[sc], so, nullptr, nullptr, dgcs::cuda::GpuProjectKernel::kWarp);
            std::vector<double> ms;
            int cert = 0;
            for (int r = 0; r < std::max(1, latency_reps); ++r) {
              dgcs::cuda::GpuProjectTimes gt;
              const auto t0 = Clock::now();
              const auto res = dgcs::cuda::project_batched(*probs[sc], sseeds[sc], so, nullptr, &gt, dgcs::cuda::GpuProjectKernel::kWarp);
              ms.push_back(ms_since(t0));
              cert = count_certified(res);
              ran_warps = gt.warps_per_problem;
            }
            if (cert == 0) ++unsolved;
            else per_scene.push_back(median(ms));
          }
          over[kname] = {{"warps_per_problem", ran_warps},
                         {"median_ms", pct(per_scene, 0.5)},
                         {"p95_ms", pct(per_scene, 0.95)},
                         {"scenes_without_certified", unsolved},
                         {"per_scene_ms", per_scene}};
        }
        std::vector<double> cpu_all;
        for (size_t sc = 0; sc < probs.size(); ++sc) {
          const auto t0 = Clock::now();
          dgcs::project_batched(*probs[sc], sseeds[sc], h.batched);
          cpu_all.push_back(ms_since(t0));
        }
        over["cpu_batched_all_seeds"] = {{"median_ms", pct(cpu_all, 0.5)}, {"p95_ms", pct(cpu_all, 0.95)}, {"threads", workers}};
        over["scenes"] = latency_scenes;
        over["k"] = latency_stop_after;
        first_over_scenes = over;
      }
      report["latency"][tname] = {{"preset", pname},
                                  {"seeds", latency_seeds},
                                  {"reps", std::max(1, latency_reps)},
                                  {"kernels", per_kernel},
                                  {"auto_kernel", auto_times.kernel},
                                  {"cpu_batched_certified", count_certified(cpu)},
                                  {"cpu_batched_ms", cpu_ms},
                                  {"cpu_batched_threads", workers}};
      if (!first_over_scenes.is_null()) report["latency"][tname]["first_over_scenes"] = first_over_scenes;
      std::fprintf(stderr, "latency %s: %s\n", tname.c_str(), report["latency"][tname].dump().c_str());
    }
  if (!gpu && latency_seeds > 0) std::fprintf(stderr, "bench_batched: --latency-seeds needs a GPU; skipped\n");
#else
  (void)latency_reps;
  if (latency_seeds > 0) std::fprintf(stderr, "bench_batched: --latency-seeds needs a CUDA build; skipped\n");
#endif
  const std::string text = report.dump(1) + "\n";
  if (!json_out.empty()) dgcs::write_file_atomic(json_out, text);
  else std::fputs(text.c_str(), stdout);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "bench_batched: %s\n", e.what());
  return 1;
}
