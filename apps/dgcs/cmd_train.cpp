// `dgcs train --data DIR --out M.safetensors [--model joint] [--beta B] [--device cpu|cuda|auto] [--steps N]
//  [--batch B] [--seed S] [--log L.csv] [size options]`: trains the joint generative model (eq. (6),
// beta times the analytic term of the dataset's task: pick-place, handover or assembly) on a
// dataset's train split (docs/dataset-format.md) on the CPU reference backend or the CUDA backend
// (--device, device_option.h); resumes from --out when it holds a run of the same settings.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>


#include "cli.h"
#include "train_factored.h"
#include "train_log.h"
#include "train_replicas.h"
#include "dgcs/backend.h"
#include "device_option.h"
#include "dgcs/cpu/cpu_backend.h"
#include "dgcs/cpu/nn_backend.h"
#include "dgcs/cpu/nn_parallel.h"
#include "dgcs/dataset/dataset.h"
#include "dgcs/dataset/dataset_reader.h"
#include "dgcs/dataset/training_split.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/png.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/problem/sampling_order.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/object_frames.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tau.h"

namespace {

using dgcs::cli::Args;
using dgcs::cli::check_writable;
using dgcs::cli::csv_row;
using dgcs::cli::kCsvHeader;
using dgcs::cli::plot_losses;
using dgcs::cli::UsageError;
namespace fs = std::filesystem;

// A split of a dataset: every scene, its tau and its solutions.
struct Split {
  std::vector<dgcs::Scene> scenes;
  dgcs::nn::GanDataset data;
  std::int64_t flipped = 0;  // quaternions made w >= 0 (train split, after loading)
};

// A split as training reads it (scenes/dataset/include/dgcs/dataset/training_split.h), with the
// solutions in float32 for the networks.
Split to_split(const dgcs::SplitData& d) {
  Split t;
  t.scenes = d.scenes;
  std::vector<float> x(d.x.begin(), d.x.end());
  t.data.x = dgcs::nn::Tensor({d.rows(), std::max(d.x_dim, 1)}, std::move(x));
  t.data.instance = d.instance;
  t.data.tau = dgcs::nn::Tensor({d.instances(), dgcs::Tau::kChannels, dgcs::Tau::kHeight, dgcs::Tau::kWidth}, d.tau);
  return t;
}

// The instances' problems (one per scene, the dataset's task).
struct TaskProblems {
  TaskProblems(const dgcs::TaskSpec& task, const std::vector<dgcs::Scene>& scenes) {
    for (const auto& s : scenes) owned.push_back(task.make_problem(s));
    for (const auto& p : owned) problems.push_back(p.get());
  }
  const dgcs::Problem& problem(size_t i) const { return *owned[i]; }
  std::vector<std::unique_ptr<dgcs::Problem>> owned;
  std::vector<const dgcs::Problem*> problems;
};

std::vector<int> parse_int_list(const std::string& text, const std::string& what) {
  if (text == "none") return {};
  std::vector<int> out;
  for (double v : dgcs::cli::parse_double_list(text, what)) {
    if (v != double(int(v)) || v < 1 || v > 65536) throw UsageError{what + ": every entry must be an integer in 1 .. 65536"};
    out.push_back(int(v));
  }
  return out;
}

int run_train(const std::vector<std::string>& argv) {
  using namespace dgcs;
  Args args(argv, {"data", "model", "beta", "device", "out", "steps", "batch", "seed", "log", "plot", "save-every", "print-every",
                   "z-dim", "encoder-channels", "feature-dim", "hidden", "critic-steps", "eval-every", "eval-scenes", "eval-seeds",
                   "threads", "critic-input", "row-scales", "betas", "bound-weight", "gpus", "replicas", "order", "sampled-parents-from", "object-frames"});
  args.expect_positional(0, "no positional argument");
  const std::string data_dir = args.require("data");
  const std::string out = args.require("out");
  const std::string model_kind = args.get("model").value_or("joint");
  if (model_kind != "joint" && model_kind != "factored") throw UsageError{"--model must be joint or factored, got '" + model_kind + "'"};
  const bool factored = model_kind == "factored";
  const std::string critic_input = args.get("critic-input").value_or("standard");
  if (critic_input != "standard" && critic_input != "identity")
    throw UsageError{"--critic-input must be standard or identity, got '" + critic_input + "'"};
  if (factored && critic_input != "standard")
    throw UsageError{"--model factored: the parents enter in the standard critic input form; --critic-input identity is the joint model's"};
  if (!factored && args.get("betas")) throw UsageError{"--betas (beta per variable) goes with --model factored"};
  if (!factored && args.get("order")) throw UsageError{"--order (the factors' sampling order) goes with --model factored"};
  const std::map<std::string, double> betas = args.get("betas") ? dgcs::cli::parse_betas(*args.get("betas")) : std::map<std::string, double>{};
  // --gpus N|all: data-parallel over N GPUs (implies --device cuda); --replicas N: the same on
  // whichever device (on the CPU: threads, a check of the data-parallel path)
  if (args.get("gpus") && args.get("replicas")) throw UsageError{"--gpus and --replicas say the same thing: give one"};
  if (args.get("gpus") && args.get("device") && *args.get("device") == "cpu")
    throw UsageError{"--gpus runs on GPUs: it does not go with --device cpu (--replicas N runs CPU replicas)"};
  long long world = args.get("gpus") ? cli::parse_gpus(args.get("gpus")) : 1;  // its count checked against the GPUs present
  if (auto r = args.get("replicas")) {
    world = cli::parse_int(*r, "--replicas");
    if (world < 1 || world > 64) throw UsageError{"--replicas must be in 1 .. 64, got " + *r};
  }
  const cli::Device device = cli::resolve_device(args.get("gpus") ? std::string("cuda") : args.get("device").value_or("auto"));
  const long long steps = cli::parse_int(args.get("steps").value_or("1000"), "--steps");
  if (steps < 1 || steps > 100000000) throw UsageError{"--steps must be in 1 .. 1e8, got " + std::to_string(steps)};
  const long long save_every = cli::parse_int(args.get("save-every").value_or("100"), "--save-every");
  if (save_every < 1) throw UsageError{"--save-every must be >= 1"};
  const long long print_every = cli::parse_int(args.get("print-every").value_or(std::to_string(std::max(1LL, steps / 20))), "--print-every");
  if (print_every < 1) throw UsageError{"--print-every must be >= 1"};
  const long long eval_every = cli::parse_int(args.get("eval-every").value_or(std::to_string(std::max(1LL, steps / 20))), "--eval-every");
  if (eval_every < 0) throw UsageError{"--eval-every must be >= 0 (0: no held-out evaluation)"};
  const long long eval_scenes = cli::parse_int(args.get("eval-scenes").value_or("8"), "--eval-scenes");
  if (eval_scenes < 0 || eval_scenes > 100000) throw UsageError{"--eval-scenes must be in 0 .. 100000"};
  const long long eval_seeds = cli::parse_int(args.get("eval-seeds").value_or("16"), "--eval-seeds");
  if (eval_seeds < 1 || eval_seeds > 100000) throw UsageError{"--eval-seeds must be in 1 .. 100000"};
  const long long threads = cli::parse_int(args.get("threads").value_or(std::to_string(online_cpus())), "--threads");
  if (threads < 1 || threads > 256) throw UsageError{"--threads must be in 1 .. 256"};
  const long long seed = cli::parse_int(args.get("seed").value_or("0"), "--seed");
  if (seed < 0) throw UsageError{"--seed must be >= 0"};
  nn::GanTrainConfig config;
  config.seed = std::uint64_t(seed);
  const long long batch = cli::parse_int(args.get("batch").value_or("64"), "--batch");
  if (batch < 1 || batch > 65536) throw UsageError{"--batch must be in 1 .. 65536, got " + std::to_string(batch)};
  config.batch = int(batch);
  if (batch % world != 0)
    throw UsageError{"--batch " + std::to_string(batch) + " does not split over " + std::to_string(world) +
                     " replicas: it must be a multiple of the replica count (each computes batch / N rows)"};
  config.beta = cli::parse_double(args.get("beta").value_or("0"), "--beta");
  if (config.beta < 0) throw UsageError{"--beta must be >= 0"};
  if (auto c = args.get("critic-steps")) {
    const long long cs = cli::parse_int(*c, "--critic-steps");
    if (cs < 1 || cs > 1000) throw UsageError{"--critic-steps must be in 1 .. 1000"};
    config.critic_steps = int(cs);
  }
  const std::string row_scales = args.get("row-scales").value_or("rows");
  if (row_scales != "rows" && row_scales != "unit") throw UsageError{"--row-scales must be rows or unit, got '" + row_scales + "'"};
  config.unit_row_scales = row_scales == "unit";
  config.bound_weight = cli::parse_double(args.get("bound-weight").value_or("1"), "--bound-weight");
  if (!(config.bound_weight >= 0)) throw UsageError{"--bound-weight must be >= 0"};
  if (auto sp = args.get("sampled-parents-from")) {
    if (!factored) throw UsageError{"--sampled-parents-from (the second phase: parents drawn by the upstream generators) goes with --model factored"};
    config.sampled_parents_from = cli::parse_int(*sp, "--sampled-parents-from");
    if (config.sampled_parents_from < 0) throw UsageError{"--sampled-parents-from must be >= 0 (0: never)"};
  }
  try {
    nn::validate_train_config(config);
  } catch (const Error& e) {
    throw UsageError{e.what()};
  }
  nn::GanModelConfig mc;
  auto dim_option = [&](const char* name, int& to) {
    if (auto v = args.get(name)) {
      const long long k = cli::parse_int(*v, std::string("--") + name);
      if (k < 1 || k > 65536) throw UsageError{std::string("--") + name + " must be in 1 .. 65536"};
      to = int(k);
    }
  };
  dim_option("z-dim", mc.z_dim);
  dim_option("feature-dim", mc.feature_dim);
  if (auto v = args.get("encoder-channels")) mc.encoder_channels = parse_int_list(*v, "--encoder-channels");
  if (auto v = args.get("hidden")) mc.generator_hidden = mc.critic_hidden = parse_int_list(*v, "--hidden");
  if (mc.encoder_channels.empty()) throw UsageError{"--encoder-channels: tau is an image, the model needs an encoder"};
  if (mc.encoder_channels.size() > 6) throw UsageError{"--encoder-channels: at most 6 layers (each halves 64 x 128)"};
  const auto log = args.get("log");
  const auto plot = args.get("plot");
  if (plot && !log) throw UsageError{"--plot P.png draws the loss log: it needs --log L.csv"};
  check_writable("--out", out);
  if (log) check_writable("--log", *log);
  if (plot) check_writable("--plot", *plot);
  if ((log && *log == out) || (plot && (*plot == out || *plot == *log)))
    throw UsageError{"--out, --log and --plot must be three different files"};
  cpu::nn::set_num_threads(int(threads));

  // The data: train split; the held-out scenes from the test split, else the last train instances.
  const DatasetInfo info = read_dataset_info(data_dir);
  const TaskSpec& task = task_spec(info.task);
  const std::string object_frames = args.get("object-frames").value_or("scene");
  if (object_frames != "scene" && object_frames != "canonical")
    throw UsageError{"--object-frames must be scene or canonical, got '" + object_frames + "'"};
  config.canonical_object_frames = object_frames == "canonical";
  if (config.canonical_object_frames && !canonical_object_frames_built(info.task))
    throw UsageError{"--object-frames canonical is built for pick-place only; " + data_dir + " is a " + info.task + " dataset"};
  SplitData train_data = read_split(info, "train");
  if (train_data.instances() == 0) throw Error(data_dir + ": the dataset has no committed train shard");
  if (config.canonical_object_frames) {
    const std::int64_t turned = to_canonical_object_frames(train_data);
    std::fprintf(stderr, "dgcs train: canonical object frames: %lld of %lld train instances turned by pi\n", (long long)turned,
                 (long long)train_data.instances());
  }
  const int x_dim = train_data.x_dim;
  if (!info.complete)
    std::fprintf(stderr, "dgcs train: warning: %s is not complete; training on its committed shards\n", data_dir.c_str());
  Split held;
  std::string held_from;
  if (eval_scenes > 0) {
    SplitData test = read_split(info, "test");
    if (config.canonical_object_frames && test.instances() > 0) to_canonical_object_frames(test);
    if (test.instances() > 0) {
      const std::int64_t k = std::min<std::int64_t>(eval_scenes, test.instances());
      held = to_split(split_instances(test, 0, k));
      held_from = "the first " + std::to_string(k) + " scenes of the test split";
    } else {
      if (train_data.instances() <= eval_scenes)
        throw Error(data_dir + ": no test split, and its " + std::to_string(train_data.instances()) +
                    " train instances are too few to hold out --eval-scenes " + std::to_string(eval_scenes) +
                    " and train on the rest (use fewer, or --eval-scenes 0 for no held-out metric)");
      held = to_split(split_instances(train_data, train_data.instances() - eval_scenes, eval_scenes));
      held_from = "the last " + std::to_string(eval_scenes) + " train instances (no test split), held out of training";
    }
  }
  Split split = to_split(train_data);
  train_data = SplitData();
  if (split.data.size() == 0) throw Error(data_dir + ": the train split holds no solution");

  const TaskProblems problems(task, split.scenes);
  const TaskProblems held_problems(task, held.scenes);
  const Problem& problem0 = problems.problem(0);
  if (problem0.num_variables() != x_dim)
    throw Error(data_dir + ": its solutions have " + std::to_string(x_dim) + " values, the " + task.name() + " problem " +
                std::to_string(problem0.num_variables()) + " variables");
  mc.x_dim = x_dim;
  mc.tau_shape = {Tau::kChannels, Tau::kHeight, Tau::kWidth};
  mc.head = nn::head_for_variables(problem0.variables(), problem0.lower(), problem0.upper());
  if (critic_input == "standard") {
    // positions, rotations (sign-free), joints and base poses standardized on the train rows
    mc.critic_input = nn::critic_input_for_variables(problem0.variables(), x_dim, split.data.x.data(), split.data.size());
  } else {
    // the critic sees x as it is: q and -q are the same rotation, so the signs are made w >= 0
    split.flipped = nn::canonicalize_quaternions(split.data.x, problem0.variables());
  }
  const nn::GanModel model = nn::make_gan_model(mc);
  split.data.validate(model);
  nn::HeldOutSet held_set;
  held_set.tau = held.data.tau;
  for (size_t i = 0; i < held.scenes.size(); ++i) held_set.problems.push_back(&held_problems.problem(i));

  if (factored) {
    cli::FactoredTrainInputs in;
    in.task = task.name();
    in.problems = problems.problems;
    in.data = &split.data;
    in.held = &held_set;
    in.held_from = held_from;
    in.data_dir = data_dir;
    in.config = config;
    in.betas = betas;
    try {
      in.order = args.get("order") ? parse_sampling_order(*problems.problems.at(0), *args.get("order"))
                                   : problems.problems.at(0)->sampling_order();
      for (const Problem* p : problems.problems) check_sampling_order(*p, in.order);  // every instance's blocks
    } catch (const Error& e) {
      throw UsageError{std::string("--order: ") + e.what()};
    }
    in.sizes = mc;
    in.threads = int(threads);
    in.device = device;
    in.world = int(world);
    in.steps = steps, in.save_every = save_every, in.print_every = print_every, in.eval_every = eval_every, in.eval_seeds = eval_seeds;
    in.out = out;
    in.log = log;
    in.plot = plot;
    return cli::run_train_factored(in);
  }

  // the joint model's analytic term (the factored trainer prepares one per factor)
  const std::unique_ptr<Backend> constraint_backend = cli::make_constraint_backend(device, int(threads));
  BatchOptions batch_options;
  batch_options.unit_scales = config.unit_row_scales;
  if (config.bound_weight > 0) batch_options.bound_weights.assign(problems.problems.at(0)->variables().size(), config.bound_weight);
  const std::unique_ptr<ProblemBatch> phi = constraint_backend->prepare(problems.problems, batch_options);
  cli::TrainReplicas replicas(device, int(world));
  const std::unique_ptr<nn::NnBackend> backend_ptr = cli::make_nn_backend(device);
  nn::NnBackend& backend = *backend_ptr;
  std::unique_ptr<nn::GanTrainer> trainer;
  std::string csv = kCsvHeader;
  nn::Checkpoint ck;
  const bool resuming = fs::exists(out);
  // every replica's trainer: from the checkpoint or fresh, the same parameters everywhere
  auto make_trainer = [&](nn::NnBackend& be, const ProblemBatch* phi_r, nn::Replica replica) {
    return resuming ? std::make_unique<nn::GanTrainer>(ck, be, split.data, phi_r, replica)
                    : std::make_unique<nn::GanTrainer>(model, config, be, split.data, phi_r, replica);
  };
  if (resuming) {
    try {
      ck = nn::load_checkpoint(out);
    } catch (const Error& e) {
      throw Error("--out '" + out + "' exists and is not a dgcs checkpoint to resume (" + e.what() + "); remove it or choose another --out");
    }
    nn::check_checkpoint_matches(ck, problem0.task(), problem0.variables());
    if (!ck.has_training_state) throw Error(out + ": a model without training state; cannot resume (choose another --out)");
    if (nn::model_to_json(ck.model) != nn::model_to_json(model))
      throw Error(out + ": holds a run of another architecture (size options or dataset bounds differ); cannot resume (use the same options or another --out)");
    if (nn::train_config_to_json(ck.config) != nn::train_config_to_json(config))
      throw Error(out + ": holds a run of other training settings (" + nn::train_config_to_json(ck.config) +
                  "); cannot resume (use the same --beta/--batch/--seed/--critic-steps or another --out)");
    if (ck.iteration > steps) throw Error(out + ": already at step " + std::to_string(ck.iteration) + ", beyond --steps " + std::to_string(steps));
    trainer = make_trainer(backend, phi.get(), replicas.replica(0, backend));
    // keep the earlier log rows up to the resumed step
    if (log && fs::exists(*log)) {
      std::istringstream in(read_file(*log));
      std::string line;
      std::getline(in, line);
      while (std::getline(in, line)) {
        char* end = nullptr;
        const long long st = std::strtoll(line.c_str(), &end, 10);
        if (line.empty() || end == line.c_str() || *end != ',') throw Error(*log + ": not a dgcs train log (a row without a step)");
        if (st <= ck.iteration) csv += line + "\n";
      }
    }
    std::fprintf(stderr, "dgcs train: resuming %s at step %lld of %lld\n", out.c_str(), (long long)ck.iteration, steps);
  } else {
    trainer = make_trainer(backend, phi.get(), replicas.replica(0, backend));
  }
  const std::string gpu_name = cli::device_description(device);
  const std::string device_text = std::string(cli::device_name(device)) + (gpu_name.empty() ? "" : " (" + gpu_name + ")");
  std::fprintf(stderr,
               "dgcs train: %s, %lld solutions of %zu instances from %s, critic input %s%s, joint model (%lld + %lld "
               "parameters), beta %g, batch %d, %s, %lld thread(s)\n",
               task.name().c_str(), (long long)split.data.size(), split.scenes.size(), data_dir.c_str(), critic_input.c_str(),
               critic_input == "identity" ? (" (" + std::to_string(split.flipped) + " quaternion signs flipped to w >= 0)").c_str() : "",
               (long long)nn::conditional_param_count(model.generator), (long long)nn::conditional_param_count(model.critic), config.beta,
               config.batch, device_text.c_str(), threads);
  if (world > 1) std::fprintf(stderr, "dgcs train: data parallel: %s, %d rows each\n", replicas.describe().c_str(), int(batch / world));
  const bool evaluating = eval_every > 0 && held_set.scenes() > 0;
  if (evaluating)
    std::fprintf(stderr, "dgcs train: held-out metric every %lld steps on %s, %lld seeds each\n", eval_every, held_from.c_str(), eval_seeds);
  auto evaluate = [&]() {
    return nn::evaluate_held_out(backend, model, trainer->generator().params.data(), held_set, int(eval_seeds), config.seed);
  };
  auto print_eval = [&](long long step, const nn::HeldOutMetric& h) {
    std::fprintf(stderr, "step %lld/%lld  held out: mean ||phi||^2 %.4g, median max violation %.4g, unprojected feasible %.3g\n", step,
                 steps, h.mean_sq, h.median_max_violation, h.feasible_fraction);
  };
  if (evaluating && trainer->iteration() == 0) {
    const nn::HeldOutMetric h = evaluate();
    csv += csv_row(0, nullptr, &h);
    print_eval(0, h);
  }

  auto save = [&]() {
    // the log and plot first, the checkpoint last: a log never lags the checkpoint it resumes with
    if (log) write_file_atomic(*log, csv);
    if (plot) plot_losses(*plot, csv);
    nn::save_checkpoint(out, trainer->checkpoint(problem0.task(), problem0.variables()));
  };
  // ranks 1 .. N-1: their own backend, analytic term and trainer; the same steps as rank 0 below
  const cli::StepRunner::LaunchGuard guard = [&](const std::function<void()>& launch) { replicas.guarded_launch(launch); };
  try {
  replicas.start([&](int rank) {
    const std::unique_ptr<Backend> cb = cli::make_constraint_backend(device, int(threads));
    const std::unique_ptr<ProblemBatch> phi_r = cb->prepare(problems.problems, batch_options);
    const std::unique_ptr<nn::NnBackend> be = cli::make_nn_backend(device);
    const std::unique_ptr<nn::GanTrainer> t = make_trainer(*be, phi_r.get(), replicas.replica(rank, *be));
    cli::StepRunner run(device, *t, guard);
    while (t->iteration() < steps) {
      replicas.check();
      const nn::GanStepLog l = run.step();
      if (!std::isfinite(l.critic.loss) || !std::isfinite(l.gen_loss))
        throw Error("replica " + std::to_string(rank) + ", step " + std::to_string(l.iteration) + ": the loss is not finite");
    }
  });
  cli::StepRunner runner(device, *trainer, guard);
  while (trainer->iteration() < steps) {
    replicas.check();
    const nn::GanStepLog l = runner.step();
    const bool eval_now = evaluating && l.iteration % eval_every == 0;
    nn::HeldOutMetric h;
    if (eval_now) h = evaluate();
    csv += csv_row(l.iteration, &l, eval_now ? &h : nullptr);
    if (!std::isfinite(l.critic.loss) || !std::isfinite(l.gen_loss)) {
      // nothing written: the checkpoint, log and plot stay those of the last save
      throw Error("step " + std::to_string(l.iteration) + ": the loss is not finite (critic " + std::to_string(l.critic.loss) +
                  ", generator " + std::to_string(l.gen_loss) + "); " + out + " and the log hold the last save (step " +
                  std::to_string((l.iteration - 1) / save_every * save_every) + ", if any); try a smaller --beta");
    }
    if (l.iteration % print_every == 0 || l.iteration == steps)
      std::fprintf(stderr, "step %lld/%lld  critic %.4g (gp %.4g)  gen %.4g (adv %.4g, analytic %.4g)\n", (long long)l.iteration, steps,
                   l.critic.loss, l.critic.gp, l.gen_loss, l.gen_adversarial, l.gen_analytic);
    if (eval_now) print_eval(l.iteration, h);
    if (l.iteration % save_every == 0 && l.iteration != steps) save();
  }
  } catch (...) {
    replicas.fail_and_rethrow(std::current_exception());  // the other replicas may wait for this one
  }
  replicas.join();
  save();
  std::fprintf(stderr, "dgcs train: wrote %s%s%s%s%s\n", out.c_str(), log ? ", " : "", log ? log->c_str() : "", plot ? ", " : "",
               plot ? plot->c_str() : "");
  return 0;
}

const bool registered = dgcs::cli::register_command(
    {"train", "train the generative model on a dataset's train split (CPU or GPU)",
     "dgcs train --data DIR --out M.safetensors [--model joint|factored] [--beta B] [--betas v=B,..] [--device cpu|cuda|auto] [--steps N]\n"
     "       [--batch B] [--seed S] [--log L.csv [--plot P.png]] [--save-every K] [--print-every K] [--critic-steps C]\n"
     "       [--z-dim Z] [--encoder-channels C1,C2,..] [--feature-dim F] [--hidden H1,H2,..]\n"
     "       [--eval-every K] [--eval-scenes S] [--eval-seeds N] [--threads T] [--critic-input standard|identity]\n"
     "       [--row-scales rows|unit] [--bound-weight W] [--gpus N|all | --replicas N] [--order v1,v2,..]\n"
     "       [--sampled-parents-from S] [--object-frames scene|canonical]\n"
     "  --model factored: one generator and critic per variable of the task's graph, sampled in its order\n"
     "  (docs/factored.md); --beta is every factor's beta_v unless --betas names the variable; --order v1,v2,..:\n"
     "  another sampling order (each variable's parents: the others of the blocks it completes; checked);\n"
     "  --sampled-parents-from S: from generator update S on, each factor's update conditions on parents drawn\n"
     "  by the upstream generators (the second phase; default 0: never).\n"
     "  --object-frames canonical: the model learns t in the object's canonical frame (yaw in (-pi/2, pi/2], which\n"
     "  tau shows; docs/object-frames.md), the dataset re-expressed exactly; sample and evaluate turn back. Pick-place.\n"
     "  defaults: --model joint, --beta 0, --device auto (cuda where a GPU is present, else cpu), --steps 1000,\n"
     "  --batch 64, --seed 0, --save-every 100,"
     "  --critic-steps 5, the docs/nn.md architecture, --threads = online CPUs (the same bits for any count),\n"
     "  --critic-input standard (the critic sees positions, rotations, joints and bases standardized, docs/nn.md;\n"
     "  identity: x as it is, quaternions made w >= 0), --row-scales rows (the analytic term's rows scaled by their\n"
     "  unit, docs/constraints.md; unit: every scale 1), --bound-weight 1 (the variables' bounds, e.g. a mobile base's\n"
     "  box around its nominal pose, as rows of the analytic term of this weight; 0: none, as before them).\n"
     "  Any task's dataset (pick-place, handover, assembly).\n"
     "  Held-out metric (docs/nn.md) at step 0 and every K steps (default steps / 20; 0: never) on S scenes\n"
     "  (default 8: the test split's first, else the last S train instances, then not trained on), N seeds each\n"
     "  (default 16), into the log's heldout_* columns. An existing --out with the same settings is resumed.\n"
     "  --gpus N|all: data-parallel on N GPUs (NCCL, loaded at run time: $DGCS_NCCL_LIBRARY or libnccl.so.2),\n"
     "  each computing batch / N rows, gradients averaged every update: the run of --batch B on one device\n"
     "  within rounding (docs/multi-gpu.md); --replicas N: the same on --device (cpu: threads, no faster).",
     run_train});

}  // namespace
