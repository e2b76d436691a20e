// `dgcs sample --model M.safetensors --scene F.json --n N --out S.npz [--project --workers W]
//  [--seed S] [--max-iter K] [--time-budget-ms B]`: seeds from the trained generator conditioned on
// the scene's tau (render_tau), optionally projected with Ipopt, written in the layout `dgcs solve`
// writes (docs/solve-format.md) so that `dgcs check` and `dgcs render --solutions` read it.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "projection_npz.h"
#include "projector_choice.h"
#include "dgcs/cpu/nn_backend.h"
#include "dgcs/error.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/problem/problem.h"
#include "dgcs/projection/pool.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tau.h"

namespace {

using dgcs::cli::Args;
using dgcs::cli::UsageError;
using nlohmann::json;

int run_sample(const std::vector<std::string>& argv) {
  using namespace dgcs;
  Args args(argv, {"model", "scene", "n", "out", "workers", "seed", "max-iter", "time-budget-ms", "device", "projector"}, {"project"});
  args.expect_positional(0, "no positional argument");
  const std::string model_path = args.require("model");
  const std::string scene_path = args.require("scene");
  const std::string out = args.require("out");
  const std::string device = args.get("device").value_or("cpu");
  if (device == "cuda") throw Error("--device cuda: cuda sampling not implemented yet");
  if (device != "cpu") throw UsageError{"--device must be cpu, got '" + device + "'"};
  const long long n = cli::parse_int(args.get("n").value_or("100"), "--n");
  if (n < 1 || n > 10000000) throw UsageError{"--n must be in 1 .. 1e7, got " + std::to_string(n)};
  const long long seed = cli::parse_int(args.get("seed").value_or("0"), "--seed");
  if (seed < 0) throw UsageError{"--seed must be >= 0"};
  const bool project = args.flag("project");
  if (!project && (args.get("workers") || args.get("max-iter") || args.get("time-budget-ms") || args.get("projector")))
    throw UsageError{"--workers, --max-iter, --time-budget-ms and --projector go with --project"};
  const std::string projector = args.get("projector").value_or("ipopt");
  cli::require_projector(projector);
  const long long workers = args.get("workers") ? cli::parse_int(*args.get("workers"), "--workers") : online_cpus();
  if (workers < 0 || workers > 4096) throw UsageError{"--workers must be in 0 .. 4096 (0: in this process)"};
  ProjectionOptions opt;
  if (auto k = args.get("max-iter")) {
    opt.max_iter = int(cli::parse_int(*k, "--max-iter"));
    if (opt.max_iter < 0) throw UsageError{"--max-iter must be >= 0"};
  }
  if (auto b = args.get("time-budget-ms")) {
    opt.time_budget_ms = cli::parse_double(*b, "--time-budget-ms");
    if (opt.time_budget_ms < 0) throw UsageError{"--time-budget-ms must be >= 0 (0: no budget)"};
  }
  {
    namespace fs = std::filesystem;
    const fs::path parent = fs::path(out).parent_path().empty() ? fs::path(".") : fs::path(out).parent_path();
    if (!fs::is_directory(parent)) throw Error("--out '" + out + "': the folder '" + parent.string() + "' does not exist");
    if (fs::is_directory(out)) throw Error("--out '" + out + "': is a folder");
    if (::access(parent.c_str(), W_OK) != 0) throw Error("--out '" + out + "': the folder '" + parent.string() + "' is not writable");
    std::error_code ec;
    for (const std::string& in : {model_path, scene_path})
      if (fs::exists(out) && fs::equivalent(out, in, ec)) throw UsageError{"--out '" + out + "' is an input (--model or --scene): it would be overwritten"};
  }

  if (!std::filesystem::is_regular_file(model_path)) throw Error("--model '" + model_path + "': no such file");
  nn::Checkpoint ck;
  try {
    ck = nn::load_checkpoint(model_path);
  } catch (const Error& e) {
    throw Error("--model '" + model_path + "': not a usable dgcs checkpoint: " + e.what());
  }
  const Scene scene = load_scene(scene_path);
  const std::unique_ptr<Problem> problem_ptr = task_spec(scene.task).make_problem(scene);
  const Problem& problem = *problem_ptr;
  try {
    nn::check_checkpoint_matches(ck, problem.task(), problem.variables());
  } catch (const Error& e) {
    throw Error("--model '" + model_path + "' does not fit --scene '" + scene_path + "': " + e.what());
  }
  const int dim = problem.num_variables();
  const Tau tau = render_tau(scene);
  if (nn::numel(ck.model.tau_shape) != std::int64_t(tau.data.size()))
    throw Error(model_path + ": the model's tau has " + std::to_string(nn::numel(ck.model.tau_shape)) + " values, render_tau " +
                std::to_string(tau.data.size()));

  cpu::CpuNnBackend backend;
  std::vector<float> xs(size_t(n) * size_t(dim));
  const nn::Array<float> gparams = nn::to_backend(backend, ck.generator);
  nn::sample_generator(backend, ck.model, gparams.data(), tau.data.data(), int(n), std::uint64_t(seed), 0, xs.data());
  std::vector<std::vector<double>> seeds(static_cast<size_t>(n), std::vector<double>(static_cast<size_t>(dim)));
  for (size_t i = 0; i < size_t(n); ++i)
    for (int k = 0; k < dim; ++k) {
      seeds[i][size_t(k)] = xs[i * size_t(dim) + size_t(k)];
      if (!std::isfinite(seeds[i][size_t(k)])) throw Error(model_path + ": the generator gave a non-finite seed (row " + std::to_string(i) + ")");
    }

  std::vector<ProjectionResult> results;
  PoolStats stats;
  std::map<std::string, int> paths;
  if (project) {
    results = cli::run_projector(projector, problem, seeds, opt, int(workers), &stats, &paths);
  } else {
    for (const auto& s : seeds) {
      ProjectionResult r;
      r.x = s;
      r.max_violation = check_violation(problem, s.data()).max_violation();
      r.feasible = r.max_violation <= opt.feasibility_tolerance;
      results.push_back(std::move(r));
    }
  }

  const size_t N = results.size();
  size_t n_feasible = 0;
  std::map<std::string, int> by_status;
  for (const auto& r : results) {
    n_feasible += r.feasible ? 1 : 0;
    ++by_status[project ? r.status_name() : std::string("not_projected")];
  }
  json statuses = json::object();
  for (const auto& [k, v] : by_status) statuses[k] = v;
  json summary = {{"scene", scene_path},
                  {"seeder", "model"},
                  {"model", model_path},
                  {"model_iteration", ck.iteration},
                  {"seed", seed},
                  {"projected", project},
                  {"projector", project ? projector : std::string("none")},
                  {"path_counts", paths},
                  {"n_seeds", N},
                  {"n_feasible", n_feasible},
                  {"success_rate", double(n_feasible) / double(N)},
                  {"feasibility_tolerance", opt.feasibility_tolerance},
                  {"workers", project ? stats.workers : 0},
                  {"wall_s", stats.wall_ms / 1000},
                  {"status_counts", statuses}};
  std::printf("dgcs sample: %zu seeds from %s (step %lld) for %s%s\n", N, model_path.c_str(), (long long)ck.iteration,
              scene_path.c_str(), project ? ", projected" : "");
  std::printf("  feasible:   %zu / %zu (%.1f %%), tolerance %.0e\n", n_feasible, N, 100.0 * double(n_feasible) / double(N),
              opt.feasibility_tolerance);

  cli::save_projection_npz(out, problem, scene, seeds, results, summary);
  std::printf("  wrote %s\n", out.c_str());
  return 0;
}

const bool registered = dgcs::cli::register_command(
    {"sample", "draw seeds from a trained model for a scene, optionally projected (Ipopt)",
     "dgcs sample --model M.safetensors --scene F.json --out S.npz [--n N] [--seed S] [--device cpu]\n"
     "       [--project [--workers W] [--max-iter K] [--time-budget-ms B] [--projector ipopt|batched|auto]]\n"
     "  defaults: --n 100, --seed 0, --workers = online CPUs (0: in this process), projection options as `dgcs solve`.\n"
     "  Without --project, x = the seeds and feasible = check_violation within the tolerance. Layout: docs/solve-format.md.",
     run_sample});

}  // namespace
