// `dgcs evaluate --model M.safetensors --data DIR [--json] [--test-instances K] [--n N]
//  [--seed S] [--workers W] [--max-iter K] [--time-budget-ms B] [--projector P] [--no-project]`: the paper's
// Table 1 metrics (section 6.3; docs/factored.md, "The metrics") of a joint or factored model on
// the first K instances of the dataset's test split, the split's stored solutions being each
// instance's reference set.
#include <cmath>
#include <memory>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
#include "device_option.h"
#include "model_sampler.h"
#include "dgcs/dataset/evaluation.h"
#include "dgcs/dataset/training_split.h"
#include "dgcs/error.h"
#include "dgcs/projection/batched.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/object_frames.h"
#include "dgcs/scenes/task.h"

namespace {

using dgcs::cli::Args;
using dgcs::cli::UsageError;

int run_evaluate(const std::vector<std::string>& argv) {
  using namespace dgcs;
  Args args(argv, {"model", "seeder", "data", "test-instances", "n", "seed", "workers", "max-iter", "time-budget-ms", "device", "projector", "object-frames"},
            {"json", "no-project"});
  args.expect_positional(0, "no positional argument");
  const std::string seeder_name = args.get("seeder").value_or("model");
  if (seeder_name != "model" && seeder_name != "rand" && seeder_name != "rand-data")
    throw UsageError{"--seeder must be model, rand or rand-data, got '" + seeder_name + "'"};
  const bool rand_data = seeder_name == "rand-data";
  const bool rand = seeder_name == "rand" || rand_data;  // no model
  if (rand && args.get("model")) throw UsageError{"--seeder " + seeder_name + " takes no --model"};
  const std::string model_path = rand ? std::string() : args.require("model");
  const std::string data_dir = args.require("data");
  EvaluationOptions o;
  const long long k = cli::parse_int(args.get("test-instances").value_or("30"), "--test-instances");
  if (k < 1 || k > 1000000) throw UsageError{"--test-instances must be in 1 .. 1e6, got " + std::to_string(k)};
  o.test_instances = int(k);
  const long long n = cli::parse_int(args.get("n").value_or("100"), "--n");
  if (n < 1 || n > 1000000) throw UsageError{"--n must be in 1 .. 1e6, got " + std::to_string(n)};
  o.samples = int(n);
  const long long seed = cli::parse_int(args.get("seed").value_or("0"), "--seed");
  if (seed < 0) throw UsageError{"--seed must be >= 0"};
  o.project = !args.flag("no-project");
  if (!o.project && (args.get("workers") || args.get("max-iter") || args.get("time-budget-ms") || args.get("projector")))
    throw UsageError{"--workers, --max-iter, --time-budget-ms and --projector go with the projection (drop --no-project)"};
  o.projector = args.get("projector").value_or("ipopt");
  try {
    require_cpu_projector(o.projector);
  } catch (const Error& e) {
    throw UsageError{std::string("--projector: ") + e.what()};
  }
  if (o.projector == "batched" && (args.get("max-iter") || args.get("time-budget-ms")))
    throw UsageError{"--max-iter and --time-budget-ms are Ipopt's: --projector batched has its own limits (use ipopt or hybrid)"};
  const long long workers = args.get("workers") ? cli::parse_int(*args.get("workers"), "--workers") : online_cpus();
  if (workers < 0 || workers > 4096) throw UsageError{"--workers must be in 0 .. 4096 (0: in this process)"};
  o.workers = int(workers);
  if (auto v = args.get("max-iter")) {
    o.projection.max_iter = int(cli::parse_int(*v, "--max-iter"));
    if (o.projection.max_iter < 0) throw UsageError{"--max-iter must be >= 0"};
  }
  if (auto b = args.get("time-budget-ms")) {
    o.projection.time_budget_ms = cli::parse_double(*b, "--time-budget-ms");
    if (o.projection.time_budget_ms < 0) throw UsageError{"--time-budget-ms must be >= 0 (0: no budget)"};
  }
  const bool as_json = args.flag("json");

  std::unique_ptr<nn::NnBackend> backend;
  std::unique_ptr<cli::ModelSampler> model_ptr;
  if (!rand) {
    backend = cli::make_nn_backend(cli::resolve_device(args.get("device").value_or("auto")));
    model_ptr = std::make_unique<cli::ModelSampler>(model_path, *backend);
  }
  const DatasetInfo info = read_dataset_info(data_dir);
  const TaskSpec& task = task_spec(info.task);
  // The frames of the comparison (docs/object-frames.md): the model's; for Rand and Rand Data the
  // scenes' unless --object-frames says. The references (and Rand Data's pool) are re-expressed in them.
  const auto frames_opt = args.get("object-frames");
  if (frames_opt && *frames_opt != "scene" && *frames_opt != "canonical")
    throw UsageError{"--object-frames must be scene or canonical, got '" + *frames_opt + "'"};
  const bool canonical = model_ptr ? model_ptr->canonical_object_frames() : frames_opt && *frames_opt == "canonical";
  if (model_ptr && frames_opt && (*frames_opt == "canonical") != canonical)
    throw UsageError{"--object-frames " + *frames_opt + ": the model " + model_path + " is in the " +
                     (canonical ? std::string("canonical") : std::string("scenes'")) + " object frames (leave the option out)"};
  if (canonical && !canonical_object_frames_built(info.task))
    throw Error(data_dir + ": canonical object frames are built for pick-place only, not for task " + info.task);
  SplitData test = read_split(info, "test");
  if (canonical) to_canonical_object_frames(test);
  if (test.instances() == 0 || test.rows() == 0)
    throw Error(data_dir + ": the dataset has no test split with solutions (the reference sets); generate it with --test-problems");
  if (model_ptr) {
    const std::unique_ptr<Problem> p0 = task.make_problem(test.scenes[0]);
    model_ptr->check_fits(*p0, "--data '" + data_dir + "' (task " + info.task + ")");
    if (model_ptr->tau_numel() * test.instances() != std::int64_t(test.tau.size()))
      throw Error(model_path + ": the model's tau has " + std::to_string(model_ptr->tau_numel()) +
                  " values per instance, the dataset's does not");
  }
  // Rand Data's pool: every solution of the train split (the paper's "choosing samples x from
  // the training dataset at random")
  std::vector<std::vector<double>> pool;
  if (rand_data) {
    SplitData train = read_split(info, "train");
    if (canonical) to_canonical_object_frames(train);
    if (train.rows() == 0) throw Error(data_dir + ": --seeder rand-data needs solutions in the train split");
    for (std::int64_t r = 0; r < train.rows(); ++r)
      pool.emplace_back(train.x.begin() + r * train.x_dim, train.x.begin() + (r + 1) * train.x_dim);
  }
  // the model's samples, Rand (the task's reference point + noise, `dgcs solve --seeder rand`) or
  // Rand Data (uniformly drawn train solutions, `dgcs solve --seeder rand-data`)
  const Seeder seeder = [&](const Problem& P, const float* tau, int count, std::uint64_t stream, std::vector<double>& x) {
    x.clear();
    if (rand) {
      const std::uint64_t s0 = std::uint64_t(seed) * 1000003u + stream;
      for (const auto& s : rand_data ? rand_data_seeds(pool, P.num_variables(), s0, count) : rand_seeds(P, task.reference_point(P), s0, count))
        x.insert(x.end(), s.begin(), s.end());
      return;
    }
    std::vector<float> xf(std::size_t(count) * std::size_t(P.num_variables()));
    model_ptr->sample(tau, count, std::uint64_t(seed), stream, xf.data());
    x.assign(xf.begin(), xf.end());
  };
  const EvaluationTable t = evaluate_seeder(task, test, seeder, o);
  if (as_json) {
    std::printf("%s\n", evaluation_table_json(t, o).c_str());
  } else {
    const std::string who = rand_data ? std::string("Rand Data seeder (train split)") : rand ? std::string("Rand seeder") :
        model_ptr->kind() + " model " + model_path + " (step " + std::to_string(model_ptr->iteration()) + ")";
    const std::string how = o.project ? ", projected (" + o.projector + ")" : " (not projected)";
    std::printf("dgcs evaluate: %s on %zu test instances of %s, %d seeds each%s\n", who.c_str(), t.instances.size(), data_dir.c_str(),
                o.samples, how.c_str());
    std::printf("  precision, coverage: mean nearest-neighbour distances (lower is better) in metre-equivalents: positions %g per m,\n"
                "  rotation angles %g per rad, joints %g per rad (1 deg = 1 cm); error: mean ||phi||^2 of the seeds\n",
                o.weights.position, o.weights.rotation, o.weights.joint);
    std::printf("%s", evaluation_table_text(t).c_str());
  }
  return 0;
}

const bool registered = dgcs::cli::register_command(
    {"evaluate", "the paper's Table 1 metrics of a model on a dataset's test split",
     "dgcs evaluate (--model M.safetensors | --seeder rand|rand-data) --data DIR [--json] [--test-instances K] [--n N] [--seed S]\n"
     "       [--device cpu|cuda|auto] [--no-project | [--workers W] [--max-iter K] [--time-budget-ms B] [--projector P]]\n"
     "       [--object-frames scene|canonical]\n"
     "  Per test instance (the first K of the test split, default 30; its stored solutions are the reference set):\n"
     "  N seeds (default 100) from the model (joint or factored): error = mean ||phi||^2, precision = mean distance\n"
     "  seed -> nearest reference, coverage = mean distance reference -> nearest seed (docs/factored.md's metric:\n"
     "  m, rotation angle and joint rad with 1 deg = 1 cm), success rate = seeds projecting feasible, the same\n"
     "  precision/coverage on the feasible solutions, mode coverage = reference modes reached / reference modes.\n"
     "  --seeder rand: the Rand baseline (the task's reference point + noise, as `dgcs solve --seeder rand`);\n"
     "  rand-data: Rand Data (uniformly drawn solutions of the dataset's train split).\n"
     "  --projector ipopt (default: the Ipopt pool, --workers processes) | batched (the batched projector on --workers\n"
     "  threads, ~100x faster, its own limits) | hybrid (batched, then Ipopt on what it leaves); all certified.\n"
     "  --object-frames: the frames of the comparison (docs/object-frames.md): a model's own (the option must agree);\n"
     "  for Rand and Rand Data the scenes' (default) or the objects' canonical frames (pick-place).",
     run_evaluate});

}  // namespace
