// `dgcs sample --model M.safetensors --scene F.json --n N --out S.npz [--project --workers W]
//  [--seed S] [--max-iter K] [--time-budget-ms B]`: seeds from the trained generator conditioned on
// the scene's tau (render_tau), optionally projected with Ipopt, written in the layout `dgcs solve`
// writes (docs/solve-format.md) so that `dgcs check` and `dgcs render --solutions` read it.
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <memory>
#include <string>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "model_sampler.h"
#include "projection_npz.h"
#include "device_option.h"
#include "shipped_models.h"
#include "projector_choice.h"
#include "seed_ranking.h"
#include "dgcs/error.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/solutions_file.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/problem/problem.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/object_frames.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tau.h"

namespace {

using dgcs::cli::Args;
using dgcs::cli::UsageError;
using nlohmann::json;

// Without --model and without a mix option: the shipped model with its shipped Rand Data pool
// (models/<task>-pool.npz) at this share, ranked from max(kShippedRankFrom, n) (measured best:
// docs/projection-speed.md, section 5); where no pool is shipped, Rand at kShippedModelRandShare.
constexpr double kShippedModelRandShare = 0.5;
constexpr double kShippedRandDataShare = 0.5;
constexpr long long kShippedRankFrom = 100;
constexpr long long kShippedRankMaxN = 1000;  // above: no default ranking (rank_seeds' cost grows as n^2)

int run_sample(const std::vector<std::string>& argv) {
  using namespace dgcs;
  Args args(argv, {"model", "scene", "n", "out", "workers", "seed", "max-iter", "time-budget-ms", "device", "projector", "stop-after", "rand-share", "gpus", "rank-from", "min-distance", "rand-data-share", "data"}, {"project"});
  args.expect_positional(0, "no positional argument");
  const std::string scene_path = args.require("scene");
  const std::optional<std::string> model_option = args.get("model");
  const std::string out = args.require("out");
  // --gpus N|all: the generator's seeds (and the GPU projector's work) split over N GPUs
  if (args.get("gpus") && args.get("device") && *args.get("device") == "cpu") throw UsageError{"--gpus does not go with --device cpu"};
  const int gpus = cli::parse_gpus(args.get("gpus"));  // before the device: a bad count is a usage error everywhere
  const cli::Device device = cli::resolve_device(args.get("gpus") ? std::string("cuda") : args.get("device").value_or("auto"));
  const long long n = cli::parse_int(args.get("n").value_or("100"), "--n");
  if (n < 1 || n > 10000000) throw UsageError{"--n must be in 1 .. 1e7, got " + std::to_string(n)};
  const long long seed = cli::parse_int(args.get("seed").value_or("0"), "--seed");
  if (seed < 0) throw UsageError{"--seed must be >= 0"};
  // The mix's default (kShipped* above, set once the scene's task is known): none with a model of the
  // user's (the paper's seeder: the generator's seeds only).
  // --rand-data-share F --data D.npz: that share Rand Data seeds instead (not with --rand-share)
  double rand_data_share = args.get("rand-data-share") ? cli::parse_double(*args.get("rand-data-share"), "--rand-data-share") : 0.0;
  if (!(rand_data_share >= 0 && rand_data_share <= 1)) throw UsageError{"--rand-data-share must be in [0, 1] (the share of Rand Data seeds in the mix)"};
  if ((rand_data_share > 0) != bool(args.get("data")))
    throw UsageError{"--rand-data-share F and --data D.npz (the solutions Rand Data draws from) go together"};
  // the shipped default (decided once the scene's task is known): no --model, no mix option
  const bool shipped_default = !model_option && !args.get("rand-share") && !args.get("rand-data-share");
  double rand_share = args.get("rand-share") ? cli::parse_double(*args.get("rand-share"), "--rand-share") : 0.0;
  if (!(rand_share >= 0 && rand_share <= 1)) throw UsageError{"--rand-share must be in [0, 1] (the share of Rand seeds in the mix)"};
  if (rand_share > 0 && rand_data_share > 0) throw UsageError{"--rand-share and --rand-data-share: give one mix"};
  cli::SeedRanking ranking = cli::parse_seed_ranking(args, n);
  const bool project = args.flag("project");
  if (!project && (args.get("workers") || args.get("max-iter") || args.get("time-budget-ms") || args.get("projector") ||
                   args.get("stop-after")))
    throw UsageError{"--workers, --max-iter, --time-budget-ms, --projector and --stop-after go with --project"};
  const std::string projector = args.get("projector").value_or("ipopt");
  cli::require_projector(projector);
  const int stop_after = cli::parse_stop_after(args.get("stop-after"), projector);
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
    for (const std::string& in : {model_option.value_or(scene_path), scene_path})
      if (fs::exists(out) && fs::equivalent(out, in, ec)) throw UsageError{"--out '" + out + "' is an input (--model or --scene): it would be overwritten"};
  }

  const Scene scene = load_scene(scene_path);
  // without --model: the task's shipped model (models/, shipped_models.h)
  const std::string model_path = model_option ? *model_option : cli::shipped_model(scene.task);
  std::string pool_path = args.get("data").value_or("");
  if (shipped_default) {
    pool_path = cli::shipped_pool(model_path, scene.task);  // beside the shipped model
    if (pool_path.empty()) {
      rand_share = kShippedModelRandShare;
    } else {
      rand_data_share = kShippedRandDataShare;
      if (!ranking.from_given && n <= kShippedRankMaxN) ranking.from = std::max(kShippedRankFrom, n);
    }
  }
  cli::check_seed_ranking(ranking);
  if (rand_data_share > 0) cli::check_pool_task(pool_path, scene.task);
  const long long drawn = ranking.draws(n);
  const std::unique_ptr<nn::NnBackend> backend_ptr = cli::make_nn_backend(device);
  cli::ModelSampler model(model_path, *backend_ptr);
  // A model in the objects' canonical frames (docs/object-frames.md) seeds the scene as it is turned
  // there: seeds, projection and check on the turned scene, then every row turned back to the file's
  // frames and checked again there.
  Scene work = scene;
  ObjectTurns turns;
  if (model.canonical_object_frames()) {
    if (!canonical_object_frames_built(scene.task))
      throw Error(model_path + ": a model in canonical object frames, which task " + scene.task + " does not have built");
    turns = to_canonical_object_frames(work);
  }
  const std::unique_ptr<Problem> problem_ptr = task_spec(scene.task).make_problem(work);
  const Problem& problem = *problem_ptr;
  model.check_fits(problem, "--scene '" + scene_path + "'");
  const int dim = problem.num_variables();
  std::vector<std::vector<double>> rand_data_pool;  // read before the generator runs: a bad file fails fast
  if (rand_data_share > 0) rand_data_pool = load_solutions(pool_path, dim);
  const Tau tau = render_tau(work);
  if (model.tau_numel() != std::int64_t(tau.data.size()))
    throw Error(model_path + ": the model's tau has " + std::to_string(model.tau_numel()) + " values, render_tau " +
                std::to_string(tau.data.size()));

  const auto g0 = std::chrono::steady_clock::now();
  std::vector<float> xs(size_t(drawn) * size_t(dim));
  if (gpus == 1) {
    model.sample(tau.data.data(), int(drawn), std::uint64_t(seed), 0, xs.data());
  } else {
    // slice r of the seeds on GPU r, cut at the sampler's chunks: the seeds of one GPU's run
    const auto slices = cli::split_rows(drawn, gpus, 256);
    cli::on_gpus(gpus, [&](int r) {
      const auto [a, b] = slices[std::size_t(r)];
      if (a == b) return;
      const std::unique_ptr<nn::NnBackend> be = cli::make_nn_backend(device);
      cli::ModelSampler m(model_path, *be);
      m.sample(tau.data.data(), int(b - a), std::uint64_t(seed), 0, xs.data() + a * dim, a);
    });
  }
  const double generator_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - g0).count();
  std::vector<std::vector<double>> seeds(static_cast<size_t>(drawn), std::vector<double>(static_cast<size_t>(dim)));
  for (size_t i = 0; i < size_t(drawn); ++i)
    for (int k = 0; k < dim; ++k) {
      seeds[i][size_t(k)] = xs[i * size_t(dim) + size_t(k)];
      if (!std::isfinite(seeds[i][size_t(k)])) throw Error(model_path + ": the generator gave a non-finite seed (row " + std::to_string(i) + ")");
    }
  // --rand-share: that share of the seeds, spread evenly, replaced by Rand seeds (seeders.h)
  mix_in_rand_seeds(problem, task_spec(scene.task).reference_point(problem), std::uint64_t(seed), rand_share, seeds);
  if (rand_data_share > 0)  // the same positions, Rand Data's seed i there
    mix_in_seeds(rand_data_seeds(rand_data_pool, dim, std::uint64_t(seed), int(drawn)), rand_data_share, seeds);
  seeds = cli::ranked_seeds(ranking, problem, std::move(seeds), n);  // --rank-from: the best n of the drawn
  const double seeding_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - g0).count();

  std::vector<ProjectionResult> results;
  PoolStats stats;
  std::map<std::string, int> paths;
  double projection_start_ms = 0;  // after the generator's start
  if (project) {
    projection_start_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - g0).count();
    results = cli::run_projector(projector, problem, seeds, opt, int(workers), &stats, &paths, stop_after, gpus);
  } else {
    for (const auto& s : seeds) {
      ProjectionResult r;
      r.x = wrap_seed_yaws(problem, s);  // base yaws by 2 pi k into their bounds, as the projection's seeds
      r.max_violation = check_violation(problem, r.x.data()).max_violation();
      r.feasible = r.max_violation <= opt.feasibility_tolerance;
      results.push_back(std::move(r));
    }
  }

  std::unique_ptr<Problem> scene_problem_ptr;  // the file's frames, where they differ
  if (turns.any()) {
    scene_problem_ptr = task_spec(scene.task).make_problem(scene);
    for (auto& s : seeds) solution_from_turned_frames(scene.task, turns, s.data(), dim);
    for (auto& r : results) {
      solution_from_turned_frames(scene.task, turns, r.x.data(), dim);
      r.max_violation = check_violation(*scene_problem_ptr, r.x.data()).max_violation();
      r.feasible = r.max_violation <= opt.feasibility_tolerance;
    }
  }
  const Problem& out_problem = scene_problem_ptr ? *scene_problem_ptr : problem;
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
                  {"model_iteration", model.iteration()},
                  {"model_kind", model.kind()},
                  {"object_frames", model.canonical_object_frames() ? "canonical" : "scene"},
                  {"objects_turned", turns.any()},
                  {"seed", seed},
                  {"rand_share", rand_share},
                  {"rand_data_share", rand_data_share},
                  {"rand_data_pool", pool_path},
                  {"rank_from", ranking.from},
                  {"seeding_ms", seeding_ms},
                  {"device", cli::device_name(device)},
                  {"gpus", gpus},
                  {"projected", project},
                  {"projector", project ? projector : std::string("none")},
                  {"path_counts", paths},
                  {"n_seeds", N},
                  {"n_feasible", n_feasible},
                  {"success_rate", double(n_feasible) / double(N)},
                  {"feasibility_tolerance", opt.feasibility_tolerance},
                  {"workers", project ? stats.workers : 0},
                  {"wall_s", stats.wall_ms / 1000},
                  {"generator_ms", generator_ms},
                  {"stop_after", stop_after},
                  {"cancelled", stats.cancelled},
                  // from the generator's start: the time a user waits for the first solution
                  {"first_feasible_ms", project && stats.first_feasible_ms >= 0 ? projection_start_ms + stats.first_feasible_ms : -1.0},
                  {"status_counts", statuses}};
  std::printf("dgcs sample: %zu seeds from %s (step %lld) for %s on %s%s\n", N, model_path.c_str(), (long long)model.iteration(),
              scene_path.c_str(), cli::device_name(device), project ? ", projected" : "");
  if (rand_share > 0 || rand_data_share > 0 || ranking.from > 0) {
    char mix[64] = "";
    if (rand_share > 0) std::snprintf(mix, sizeof mix, " with Rand's (share %.2g)", rand_share);
    if (rand_data_share > 0) std::snprintf(mix, sizeof mix, " with Rand Data's (share %.2g)", rand_data_share);
    std::printf("  seeds: the model's%s%s%s%s\n", mix, rand_data_share > 0 ? (" from " + pool_path).c_str() : "",
                ranking.from > 0 ? ", the least violating of " : "", ranking.from > 0 ? std::to_string(ranking.from).c_str() : "");
  }
  std::printf("  feasible:   %zu / %zu (%.1f %%), tolerance %.0e\n", n_feasible, N, 100.0 * double(n_feasible) / double(N),
              opt.feasibility_tolerance);
  if (project)
    std::printf("  generator %.1f ms; %s\n", generator_ms,
                cli::first_feasible_line(summary["first_feasible_ms"].get<double>(), "the generator's start", stop_after,
                                         stats.cancelled)
                    .c_str());

  cli::save_projection_npz(out, out_problem, scene, seeds, results, summary);
  std::printf("  wrote %s\n", out.c_str());
  return 0;
}

const bool registered = dgcs::cli::register_command(
    {"sample", "draw seeds from a trained model for a scene, optionally projected (Ipopt)",
     "dgcs sample [--model M.safetensors] (joint or factored) --scene F.json --out S.npz [--n N] [--seed S] [--device cpu|cuda|auto]\n"
     "       [--rand-share F | --rand-data-share F --data D.npz] [--rank-from N [--min-distance D]] [--gpus N|all]\n"
     "       [--project [--workers W] [--max-iter K] [--time-budget-ms B] [--projector ipopt|batched|gpu|auto] [--stop-after K]]\n"
     "  defaults: --model the scene task's shipped model (models/<task>.safetensors; DGCS_MODELS names another\n"
     "  folder), --n 100, --seed 0, --device auto (the generator on the GPU where one is present; the projection\n"
     "  on the CPU unless --projector gpu or auto with a GPU), --workers = online CPUs (0: in this process), projection options as `dgcs solve`\n"
     "  (--stop-after K: return once K seeds projected feasibly; the report's first_feasible_ms counts from the generator's start).\n"
     "  --rand-share F: that share of the seeds, spread evenly (0.5: every second, the first the model's), are Rand\n"
     "  seeds (`dgcs solve --seeder rand --seed S`'s of the same index) instead of the model's: they reach the instances\n"
     "  the model has not learned. Default without --model and without a mix option: where the task ships a Rand Data\n"
     "  pool beside its model (models/<task>-pool.npz: assembly, handover), --rand-data-share 0.5 from it with --rank-from\n"
     "  max(100, n) for n <= 1000 (--rank-from 0: not ranked)\n"
     "  (on 200 fresh instances 2.58 / 2.66 trials to solve one, against 2.75 / 3.46 with Rand 0.5: docs/projection-speed.md,\n"
     "  section 5); otherwise (pick-place) --rand-share 0.5 (3.78 trials against 4.82 alone and Rand's 4.27: docs/nn.md).\n"
     "  With --model: the model's seeds only, unless a mix is asked for.\n"
     "  Without --project, x = the seeds (mobile bases' yaws wrapped by 2 pi k into their bounds, as the projection\n"
     "  starts from them) and feasible = check_violation within the tolerance. Layout: docs/solve-format.md.\n"
     "  --gpus N|all: the seeds drawn on N GPUs (slices of the one run's: the same seeds), and --projector gpu's\n"
     "  work split over them (docs/multi-gpu.md).\n"
     "  --rand-data-share F --data D.npz: that share Rand Data seeds (`dgcs solve --seeder rand-data`'s of the same index)\n"
     "  instead (not with --rand-share). --rank-from N: N seeds drawn (mixed as above), the --n kept those of\n"
     "  least squared violation, in that order (as `dgcs solve --rank-from`). With both, Handover on 200 fresh instances\n"
     "  needs 2.49 trials against Rand Data's 3.28 (docs/projection-speed.md, \"Ranked seeds\").",
     run_sample});

}  // namespace
