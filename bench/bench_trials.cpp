// Trials to solve a test instance (paper, section 6.4 and Fig. 6): for each test instance of a
// dataset, `trials` independent seeds are projected; the instance's trial count is the index of
// the first seed whose projection is feasible (1-based), or `trials` when none is (the paper
// counts an unsolved instance as solved with the maximum, 10). A plain program, not a Google
// Benchmark: one measurement is many projections.
//   bench_trials --data DIR [--seeder rand-data|rand|deep --model M.safetensors] [--trials 10]
//                [--repeats 1] [--test-problems M] [--workers W] [--seed S] [--max-iter I]
//                [--json OUT.json] [--difficulty hard|easy] [--device cpu|cuda] [--pool DIR]
//                [--first-feasible N] [--first-feasible-projector ipopt|hybrid|gpu] [--rand-share F]
//                [--rand-data-share F] [--rank-from N [--min-distance D]] [--pool-rows K]
// --rand-share F (with --seeder deep): the share F of each instance's seeds replaced by Rand seeds,
// spread evenly (mix_in_rand_seeds, seeders.h: F = 0.5 alternates the generator's and Rand's,
// the first trial the generator's); the Rand seeds from the same stream as the generator's z.
// --rand-data-share F (with --seeder deep, not with --rand-share): the same, with Rand Data seeds.
// --pool-rows K: the pool thinned to K evenly spread rows (thin_rows: what `dgcs dataset pool --rows K`
// ships). --rank-from N (any seeder): each instance's tried seeds are the first of rank_seeds (seeders.h)
// over N drawn ones: ordered by seed_violation_sq (the analytic term's squared violation), those
// within --min-distance D (default 0.05, RMS over components in units of their bound range) of a
// seed already taken pushed to the end.
// --pool DIR: the Rand Data pool from the train split of another dataset of the same task and preset
// (default: --data's own), so a dataset made only for its test split can be measured against a large pool.
// --difficulty: the scene preset the dataset must have been made with (refused otherwise); the
// report records the dataset's preset either way.
// rand-data: seeds drawn uniformly from the train split's solutions (other instances of the same
// family); rand: the task's reference point plus noise (seeders.h); deep: the trained generator of
// --model (a `dgcs train` checkpoint of the dataset's task) conditioned on the instance's tau
// (render_tau), `trials` seeds per instance from z ~ PhiloxStream(seed', 0) (seed' as for the other
// seeders), on the CPU backend (--device cuda: the CUDA one, where built); the report adds the
// generator's time (tau rendering included) and its share of the wall time. Ipopt as in datasets: no
// wall-clock budget, max_iter I (default 150, the projector's default).
// --first-feasible N: then, per test instance, the time a user waits for its first solution: N fresh
// seeds (the seeder's own time counted: for deep, tau's rendering and the generator) projected by the
// pool with stop_after_feasible 1 (one pool call per instance, its workers' start included), from the
// seeder's start to the first feasible result; median and p95 over the instances solved, and how many
// were not solved by N seeds. --first-feasible-projector (default ipopt, the pool as above): hybrid
// the batched projector on --workers CPU threads first, then the pool with stop_after_feasible 1 on
// what it left (none when it certified one: `dgcs solve --projector auto --stop-after 1`); gpu the
// same with the batched half on the GPU (where built; `--projector gpu`). The trials themselves stay
// Ipopt's (the paper's setting). Also reported from the trials: distinct feasible solutions (per instance,
// none within 1e-3 in x of another) per second of the whole trials run.
// Reports per repeat: instances solved within the trials, mean trials over instances; over the
// repeats their mean; the standard deviation over instances of their mean trials (the paper's
// "+-"), that over repeats of the mean (its noise); a histogram of per-instance mean trials.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dgcs/cpu/nn_backend.h"
#include "dgcs/dataset/dataset_reader.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/projection/batched.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tau.h"
#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/batched_projector_gpu.h"
#include "dgcs/kernels/nn_backend.h"
#endif

namespace {

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / double(v.size());
}
double stddev(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}

// The q-quantile (0..1) of v by linear interpolation between order statistics; 0 when empty.
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const size_t lo = size_t(pos), hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - double(lo)) * (v[hi] - v[lo]);
}

long long parse_int(const std::string& opt, const std::string& v, long long lo) {
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || *end || errno || x < lo)
    throw dgcs::Error(opt + " must be an integer >= " + std::to_string(lo) + ", got '" + v + "'");
  return x;
}

int run(int argc, char** argv) {
  using nlohmann::json;
  std::string data, pool_dir, seeder = "rand-data", json_out, difficulty, model_path, device = "cpu", first_projector = "ipopt";
  int trials = 10, repeats = 1, workers = dgcs::online_cpus(), max_iter = 150, first_feasible = 0;
  long long test_problems = -1;
  unsigned long long seed = 0;
  double rand_share = 0, rand_data_share = 0, min_distance = 0.05;
  int rank_from = 0;
  long long pool_rows = 0;
  for (int i = 1; i < argc; i += 2) {
    const std::string a = argv[i];
    if (i + 1 >= argc) throw dgcs::Error(a + " needs a value");
    const std::string v = argv[i + 1];
    if (a == "--data") data = v;
    else if (a == "--pool") pool_dir = v;
    else if (a == "--seeder") seeder = v;
    else if (a == "--trials") trials = int(parse_int(a, v, 1));
    else if (a == "--repeats") repeats = int(parse_int(a, v, 1));
    else if (a == "--test-problems") test_problems = parse_int(a, v, 1);
    else if (a == "--workers") workers = int(parse_int(a, v, 0));
    else if (a == "--seed") seed = (unsigned long long)parse_int(a, v, 0);
    else if (a == "--max-iter") max_iter = int(parse_int(a, v, 1));
    else if (a == "--first-feasible") first_feasible = int(parse_int(a, v, 1));
    else if (a == "--first-feasible-projector") first_projector = v;
    else if (a == "--json") json_out = v;
    else if (a == "--rand-share") {
      char* end = nullptr;
      rand_share = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(rand_share >= 0 && rand_share <= 1))
        throw dgcs::Error("--rand-share must be a number in [0, 1], got '" + v + "'");
    }
    else if (a == "--rand-data-share") {
      char* end = nullptr;
      rand_data_share = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(rand_data_share >= 0 && rand_data_share <= 1))
        throw dgcs::Error("--rand-data-share must be a number in [0, 1], got '" + v + "'");
    }
    else if (a == "--rank-from") {
      const long long r = parse_int(a, v, 0);
      if (r > 10000000) throw dgcs::Error("--rank-from must be at most 1e7, got " + v);
      rank_from = int(r);
    }
    else if (a == "--pool-rows") pool_rows = parse_int(a, v, 1);
    else if (a == "--min-distance") {
      char* end = nullptr;
      min_distance = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(min_distance >= 0) || !std::isfinite(min_distance))
        throw dgcs::Error("--min-distance must be a number >= 0, got '" + v + "'");
    }
    else if (a == "--model") model_path = v;
    else if (a == "--device") device = v;
    else if (a == "--difficulty") difficulty = dgcs::difficulty_name(dgcs::parse_difficulty(v));
    else throw dgcs::Error("unknown option " + a);
  }
  if (data.empty()) throw dgcs::Error("--data DIR (a dataset with train and test splits) is required");
  if (seeder != "rand-data" && seeder != "rand" && seeder != "deep") throw dgcs::Error("--seeder must be rand-data, rand or deep");
  if ((seeder == "deep") != !model_path.empty()) throw dgcs::Error("--model M.safetensors goes with --seeder deep (and it needs one)");
  if (rand_data_share > 0 && (seeder != "deep" || rand_share > 0))
    throw dgcs::Error("--rand-data-share goes with --seeder deep, without --rand-share (a mix of the generator's seeds and Rand Data's)");
  if (rand_share > 0 && seeder != "deep") throw dgcs::Error("--rand-share goes with --seeder deep (a mix of the generator's seeds and Rand's)");
  bool min_distance_given = false;
  for (int i = 1; i < argc; i += 2) min_distance_given = min_distance_given || std::string(argv[i]) == "--min-distance";
  if (min_distance_given && rank_from == 0) throw dgcs::Error("--min-distance goes with --rank-from");
  if (rank_from > 0 && rank_from < trials)
    throw dgcs::Error("--rank-from " + std::to_string(rank_from) + ": the candidates must be at least --trials (" + std::to_string(trials) + ")");
  if (device != "cpu" && device != "cuda") throw dgcs::Error("--device must be cpu or cuda, got '" + device + "'");
  if (first_projector != "ipopt" && first_projector != "hybrid" && first_projector != "gpu")
    throw dgcs::Error("--first-feasible-projector must be ipopt, hybrid or gpu, got '" + first_projector + "'");
#if !defined(DGCS_WITH_CUDA)
  if (first_projector == "gpu") throw dgcs::Error("--first-feasible-projector gpu: this build has no CUDA");
#endif
  if (!json_out.empty()) {  // fail now, not after the run
    const auto parent = std::filesystem::absolute(json_out).parent_path();
    if (!std::filesystem::is_directory(parent)) throw dgcs::Error("--json: the folder " + parent.string() + " does not exist");
  }

  dgcs::DatasetSplitRows train = dgcs::read_dataset_split(pool_dir.empty() ? data : pool_dir, "train");
  if (pool_rows > 0) train.x = dgcs::thin_rows(train.x, std::size_t(pool_rows));  // as `dgcs dataset pool --rows`
  const dgcs::DatasetSplitRows test = dgcs::read_dataset_split(data, "test");
  if (!pool_dir.empty() && (train.task != test.task || train.spec.difficulty != test.spec.difficulty))
    throw dgcs::Error("--pool " + pool_dir + ": a " + train.task + " dataset of difficulty '" + train.spec.difficulty +
                      "', but --data " + data + " is " + test.task + " / '" + test.spec.difficulty + "'");
  const dgcs::TaskSpec& task = dgcs::task_spec(train.task);
  if (!difficulty.empty() && train.spec.difficulty != difficulty)
    throw dgcs::Error(data + ": a dataset of difficulty '" + train.spec.difficulty + "', not '" + difficulty + "'");
  if ((seeder == "rand-data" || rand_data_share > 0) && train.x.empty()) throw dgcs::Error(data + ": the train split has no solutions");
  long long M = (long long)test.scenes.size();
  if (test_problems >= 0) M = std::min(M, test_problems);
  if (M < 1) throw dgcs::Error(data + ": no test instances");

  // The deep seeder's model, checked against the dataset's task, and its backend.
  dgcs::nn::Checkpoint ck;
  std::unique_ptr<dgcs::nn::NnBackend> backend;
  dgcs::nn::Array<float> gparams;
  if (seeder == "deep") {
    ck = dgcs::nn::load_checkpoint(model_path);
    const std::unique_ptr<dgcs::Problem> p0 = task.make_problem(test.scenes.at(0));
    dgcs::nn::check_checkpoint_matches(ck, p0->task(), p0->variables());
#if defined(DGCS_WITH_CUDA)
    if (device == "cuda") backend = std::make_unique<dgcs::cuda::CudaNnBackend>();
#endif
    if (device == "cuda" && !backend) throw dgcs::Error("--device cuda: this build has no CUDA");
    if (!backend) backend = std::make_unique<dgcs::cpu::CpuNnBackend>();
    gparams = dgcs::nn::to_backend(*backend, ck.generator);
  }
  double generator_s = 0;
  auto deep_seeds = [&](const dgcs::Scene& scene, int dim, std::uint64_t s, int n) {
    const auto g0 = std::chrono::steady_clock::now();
    const dgcs::Tau tau = dgcs::render_tau(scene);
    if (dgcs::nn::numel(ck.model.tau_shape) != std::int64_t(tau.data.size())) throw dgcs::Error(model_path + ": the model's tau shape is not render_tau's");
    std::vector<float> x(size_t(n) * size_t(dim));
    dgcs::nn::sample_generator(*backend, ck.model, gparams.data(), tau.data.data(), n, s, 0, x.data());
    std::vector<std::vector<double>> out(static_cast<size_t>(n), std::vector<double>(static_cast<size_t>(dim)));
    for (size_t i = 0; i < size_t(n); ++i)
      for (size_t k = 0; k < size_t(dim); ++k) out[i][k] = x[i * size_t(dim) + k];
    generator_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - g0).count();
    return out;
  };

  dgcs::ProjectionOptions opt;
  opt.time_budget_ms = 0;
  opt.max_iter = max_iter;
  dgcs::PoolOptions pool;
  pool.workers = workers;

  std::vector<std::vector<double>> per_instance_trials(static_cast<size_t>(M));  // over repeats
  std::vector<std::vector<int>> per_instance_first(static_cast<size_t>(M));       // over repeats; 0: unsolved
  std::vector<double> solved_frac, mean_trials;
  long long solves = 0, feasible = 0, distinct = 0;
  std::vector<std::vector<std::vector<double>>> kept(static_cast<size_t>(M));  // distinct feasible x per instance
  double solve_ms = 0;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::unique_ptr<dgcs::Problem>> problems;
  std::vector<const dgcs::Problem*> problem_ptrs;
  for (long long j = 0; j < M; ++j) {
    problems.push_back(task.make_problem(test.scenes[size_t(j)]));
    problem_ptrs.push_back(problems.back().get());
  }
  // test instance j's n seeds from the chosen seeder, stream s
  auto drawn_seeds = [&](long long j, std::uint64_t s, int n) {
    const dgcs::Problem& problem = *problems[size_t(j)];
    if (seeder == "rand-data") return dgcs::rand_data_seeds(train.x, problem.num_variables(), s, n);
    if (seeder == "rand") return dgcs::rand_seeds(problem, task.reference_point(problem), s, n);
    auto out = deep_seeds(test.scenes[size_t(j)], problem.num_variables(), s, n);
    dgcs::mix_in_rand_seeds(problem, task.reference_point(problem), s, rand_share, out);
    if (rand_data_share > 0)  // the same positions as a Rand mix, Rand Data's seed i there
      dgcs::mix_in_seeds(dgcs::rand_data_seeds(train.x, problem.num_variables(), s, n), rand_data_share, out);
    return out;
  };
  // --rank-from N: the n tried are the first n of rank_seeds over N drawn (ranking time in rank_s)
  double rank_s = 0;
  auto instance_seeds = [&](long long j, std::uint64_t s, int n) {
    if (rank_from == 0) return drawn_seeds(j, s, n);
    const auto candidates = drawn_seeds(j, s, std::max(n, rank_from));
    const auto r0 = std::chrono::steady_clock::now();
    auto out = dgcs::rank_seeds(*problems[size_t(j)], candidates, n, min_distance);
    rank_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();
    return out;
  };
  for (int r = 0; r < repeats; ++r) {
    // every instance's trials in one pool: the workers stay busy across instances
    std::vector<std::vector<double>> seeds;
    std::vector<int> problem_of;
    for (long long j = 0; j < M; ++j) {
      const std::uint64_t s = (std::uint64_t(seed) << 40) ^ (std::uint64_t(r) << 24) ^ std::uint64_t(j);
      const auto sj = instance_seeds(j, s, trials);
      for (const auto& x : sj) {
        seeds.push_back(x);
        problem_of.push_back(int(j));
      }
    }
    const auto results = dgcs::project_all(problem_ptrs, problem_of, seeds, opt, pool);
    int solved = 0;
    double trials_sum = 0;
    for (long long j = 0; j < M; ++j) {
      int first = trials;  // unsolved counts as `trials`
      bool ok = false;
      for (int k = 0; k < trials; ++k) {
        const auto& res = results[size_t(j * trials + k)];
        ++solves;
        solve_ms += res.wall_ms;
        if (res.feasible) {
          ++feasible;
          if (!ok) first = k + 1;
          ok = true;
          bool seen = false;
          for (const auto& y : kept[size_t(j)]) {
            double d2 = 0;
            for (size_t c = 0; c < y.size(); ++c) d2 += (y[c] - res.x[c]) * (y[c] - res.x[c]);
            if (d2 < 1e-6) {
              seen = true;
              break;
            }
          }
          if (!seen) {
            kept[size_t(j)].push_back(res.x);
            ++distinct;
          }
        }
      }
      solved += ok;
      trials_sum += first;
      per_instance_trials[size_t(j)].push_back(first);
      per_instance_first[size_t(j)].push_back(ok ? first : 0);
    }
    solved_frac.push_back(double(solved) / double(M));
    mean_trials.push_back(trials_sum / double(M));
    std::fprintf(stderr, "repeat %d: %d of %lld solved within %d trials, mean trials %.2f\n", r, solved, M, trials,
                 trials_sum / double(M));
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const double trials_generator_s = generator_s;  // the pass below adds its own
  // the time to an instance's first solution (--first-feasible N)
  std::vector<double> first_ms;
  long long first_unsolved = 0;
  std::map<std::string, int> first_paths;  // the path of each instance's first feasible result
  if (first_feasible > 0) {
    dgcs::PoolOptions fp = pool;
    fp.stop_after_feasible = 1;
    dgcs::HybridOptions hybrid;
    hybrid.batched.threads = std::max(1, workers);
    hybrid.batched.feasibility_tolerance = opt.feasibility_tolerance;
    hybrid.ipopt = opt;
    hybrid.pool = fp;
    if (first_projector != "ipopt" && !dgcs::batched_supports(*problems.at(0)))
      throw dgcs::Error("--first-feasible-projector " + first_projector + ": the batched projector does not support task " + train.task);
    for (long long j = 0; j < M; ++j) {
      const dgcs::Problem& problem = *problems[size_t(j)];
      const std::uint64_t s = (std::uint64_t(seed) << 40) ^ (std::uint64_t(repeats + 1) << 24) ^ std::uint64_t(j) ^ (1ull << 39);
      const auto c0 = std::chrono::steady_clock::now();
      const auto sj = instance_seeds(j, s, first_feasible);
      const double seeding_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - c0).count();
      dgcs::PoolStats st;
      if (first_projector == "ipopt") {
        (void)dgcs::project_all(problem, sj, opt, fp, &st);
        if (st.first_feasible_ms >= 0) ++first_paths["ipopt"];
      } else {
        // the batched half, timed on its own: its certified results come together, before the pool's
        const auto b0 = std::chrono::steady_clock::now();
        std::vector<dgcs::ProjectionResult> b;
#if defined(DGCS_WITH_CUDA)
        if (first_projector == "gpu") {
          dgcs::BatchedOptions g = hybrid.batched;
          g.stop_after_converged = 1;  // the warp kernel stops the rest once one converged
          b = dgcs::cuda::project_batched(problem, sj, g);
        }
#endif
        if (first_projector == "hybrid") b = dgcs::project_batched(problem, sj, hybrid.batched);
        const double batched_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - b0).count();
        std::vector<dgcs::ProjectionPath> paths;
        (void)dgcs::project_hybrid_from(problem, sj, std::move(b), hybrid, &paths, &st);
        if (st.first_feasible_ms >= 0) {
          st.first_feasible_ms += batched_ms;
          const bool batched = std::count(paths.begin(), paths.end(), dgcs::ProjectionPath::kBatched) > 0;
          ++first_paths[batched ? (first_projector == "gpu" ? "gpu" : "batched") : "ipopt"];
        }
      }
      if (st.first_feasible_ms >= 0) first_ms.push_back(seeding_ms + st.first_feasible_ms);
      else ++first_unsolved;
    }
    std::fprintf(stderr, "first feasible: median %.1f ms, p95 %.1f ms over %zu instances; %lld not solved by %d seeds\n",
                 percentile(first_ms, 0.5), percentile(first_ms, 0.95), first_ms.size(), first_unsolved, first_feasible);
  }
  std::map<int, int> hist;  // per-instance mean trials, rounded to the nearest integer
  std::vector<double> instance_means;
  for (const auto& v : per_instance_trials) {
    instance_means.push_back(mean(v));
    ++hist[int(std::lround(mean(v)))];
  }
  json h = json::object();
  for (const auto& [k, n] : hist) h[std::to_string(k)] = n;
  const json report = {{"task", train.task},
                       {"data", data},
                       {"pool", pool_dir.empty() ? data : pool_dir},
                       {"seeder", seeder},
                       {"rand_share", rand_share},
                       {"rand_data_share", rand_data_share},
                       {"rank_from", rank_from},
                       {"pool_rows", pool_rows},
                       {"min_distance", rank_from > 0 ? min_distance : 0.0},
                       {"rank_s", rank_s},
                       {"difficulty", train.spec.difficulty},
                       {"train_solutions", train.x.size()},
                       {"test_instances", M},
                       {"trials", trials},
                       {"repeats", repeats},
                       {"workers", workers},
                       {"max_iter", max_iter},
                       {"solved_within_trials_mean", mean(solved_frac)},
                       {"solved_within_trials_std", stddev(solved_frac)},
                       {"mean_trials", mean(mean_trials)},
                       // the paper's "3.86 +- 1.29": the spread over instances of their mean trials
                       {"mean_trials_std_over_instances", stddev(instance_means)},
                       // the spread of the mean over the repeats (its run-to-run noise)
                       {"mean_trials_std_over_repeats", stddev(mean_trials)},
                       {"per_seed_success_rate", solves ? double(feasible) / double(solves) : 0.0},
                       {"solves", solves},
                       {"mean_solve_ms", solves ? solve_ms / double(solves) : 0.0},
                       {"wall_s", wall_s},
                       {"model", model_path},
                       {"device", seeder == "deep" ? device : std::string()},
                       {"generator_s", trials_generator_s},
                       {"generator_share_of_wall", wall_s > 0 ? trials_generator_s / wall_s : 0.0},
                       {"distinct_feasible", distinct},
                       {"distinct_feasible_per_s", wall_s > 0 ? double(distinct) / wall_s : 0.0},
                       {"first_feasible_seeds", first_feasible},
                       {"first_feasible_ms_median", first_ms.empty() ? -1.0 : percentile(first_ms, 0.5)},
                       {"first_feasible_ms_p95", first_ms.empty() ? -1.0 : percentile(first_ms, 0.95)},
                       {"first_feasible_unsolved", first_unsolved},
                       {"first_feasible_projector", first_projector},
                       // which path gave each solved instance its first feasible result ("ipopt", "batched", "gpu")
                       {"first_feasible_paths", first_paths},
                       {"histogram_mean_trials", h},
                       {"per_instance_mean_trials", instance_means},
                       // per instance, per repeat: the first feasible trial (1-based), 0 when none was
                       // (the cumulative solved-vs-trials curve, Fig. 7: bench_trials_plot --cumulative)
                       {"per_instance_first_trial", per_instance_first}};
  std::printf("%s\n", report.dump(2).c_str());
  if (!json_out.empty()) dgcs::write_file_atomic(json_out, report.dump(2) + "\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_trials: %s\n", e.what());
    return 1;
  }
}
