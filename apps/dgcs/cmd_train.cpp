// `dgcs train --data DIR --out M.safetensors [--model joint] [--beta B] [--device cpu] [--steps N]
//  [--batch B] [--seed S] [--log L.csv] [size options]`: trains the joint generative model (eq. (6),
// beta times the analytic term of the dataset's task: pick-place, handover or assembly) on a
// dataset's train split (docs/dataset-format.md) with the CPU reference backend; resumes from --out
// when it holds a run of the same settings.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "dgcs/backend.h"
#include "dgcs/cpu/cpu_backend.h"
#include "dgcs/cpu/nn_backend.h"
#include "dgcs/cpu/nn_parallel.h"
#include "dgcs/dataset/dataset.h"
#include "dgcs/dataset/dataset_reader.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/png.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tau.h"

namespace {

using dgcs::cli::Args;
using dgcs::cli::UsageError;
using nlohmann::json;
namespace fs = std::filesystem;

// A split of a dataset: every scene, its tau and its solutions.
struct Split {
  std::vector<dgcs::Scene> scenes;
  dgcs::nn::GanDataset data;
  std::int64_t flipped = 0;  // quaternions made w >= 0 (train split, after loading)
};

const std::string& npz_entry(const dgcs::NpzFile& z, const std::string& name, const std::string& path) {
  const std::string* e = z.find(name);
  if (!e) throw dgcs::Error(path + ": no entry '" + name + "'");
  return *e;
}

struct Manifest {
  std::string path;
  std::string task;  // the dataset's task (a known one)
  json j;
  std::vector<json> shards(const std::string& split) const {
    std::vector<json> out;
    for (const auto& r : j.at("shards"))
      if (r.at("split").get<std::string>() == split) out.push_back(r);
    std::sort(out.begin(), out.end(), [](const json& a, const json& b) { return a.at("shard").get<int>() < b.at("shard").get<int>(); });
    return out;
  }
};

Manifest load_manifest(const std::string& dir) {
  using namespace dgcs;
  if (!fs::exists(dir)) throw Error("--data '" + dir + "': no such folder");
  if (!fs::is_directory(dir)) throw Error("--data '" + dir + "': not a folder (a dataset is a folder with a manifest.json)");
  Manifest m;
  m.path = (fs::path(dir) / "manifest.json").string();
  if (!fs::exists(m.path)) throw Error("--data '" + dir + "': no manifest.json (not a dgcs dataset)");
  try {
    m.j = json::parse(read_file(m.path));
  } catch (const json::exception& e) {
    throw Error(m.path + ": not JSON (" + e.what() + ")");
  }
  try {
    if (!m.j.is_object() || m.j.value("format", std::string()) != "dgcs-dataset") throw Error(m.path + ": not a dgcs dataset manifest");
    m.task = m.j.contains("spec") ? m.j.at("spec").value("task", std::string("pick-place")) : std::string("pick-place");
    try {
      (void)task_spec(m.task);
    } catch (const Error& e) {
      throw Error(m.path + ": a dataset of task '" + m.task + "': " + e.what());
    }
    (void)m.shards("train");  // every record has a split and a shard number
  } catch (const json::exception& e) {
    throw Error(m.path + ": a malformed manifest (" + e.what() + ")");
  }
  return m;
}

// x_dim: the problem's variable count (<= 0: that of the stored rows, the same in every shard).
Split load_split(const std::string& dir, const Manifest& m, const std::string& split_name, int x_dim) {
  using namespace dgcs;
  Split t;
  std::vector<float> tau, x;
  std::vector<json> shards;
  try {
    shards = m.shards(split_name);
  } catch (const json::exception& e) {
    throw Error(m.path + ": a malformed manifest (" + e.what() + ")");
  }
  for (const auto& r : shards) {
    int shard = 0;
    long long first = 0, count = 0;
    try {
      shard = r.at("shard").get<int>();
      first = r.at("first_instance").get<long long>();
      count = r.at("instances").get<long long>();
    } catch (const json::exception& e) {
      throw Error(m.path + ": a malformed " + split_name + " shard record (" + e.what() + ")");
    }
    const std::string why = verify_shard(dir, split_name, shard);
    if (!why.empty()) throw Error(split_name + " shard " + std::to_string(shard) + " fails its checksums: " + why);
    const std::string base = dataset_shard_base(dir, split_name, shard);
    const size_t row0 = t.scenes.size();
    for (Scene& sc : read_shard_scenes(base, count)) {
      t.scenes.push_back(std::move(sc));
      if (t.scenes.back().task != m.task)
        throw Error(base + ".scenes.json: a scene of task '" + t.scenes.back().task + "' in a dataset of task '" + m.task + "'");
    }
    const NpyArray ta = load_npy(base + ".tau.npy");
    if (ta.shape != std::vector<std::size_t>{size_t(count), size_t(Tau::kChannels), size_t(Tau::kHeight), size_t(Tau::kWidth)})
      throw Error(base + ".tau.npy: wrong shape (expected (" + std::to_string(count) + ", 4, 64, 128))");
    const auto tv = ta.values<float>();
    for (float v : tv)
      if (!std::isfinite(v)) throw Error(base + ".tau.npy: a non-finite value");
    tau.insert(tau.end(), tv.begin(), tv.end());
    const NpzFile z = read_npz(base + ".solutions.npz");
    const NpyArray xa = decode_npy(npz_entry(z, "x", base + ".solutions.npz"));
    const auto inst = decode_npy(npz_entry(z, "instance", base + ".solutions.npz")).values<std::int32_t>();
    if (x_dim <= 0 && xa.shape.size() == 2) x_dim = int(xa.shape[1]);
    if (xa.shape.size() != 2 || xa.shape[0] != inst.size() || xa.shape[1] != size_t(x_dim))
      throw Error(base + ".solutions.npz: x has the wrong shape (expected (" + std::to_string(inst.size()) + ", " + std::to_string(x_dim) +
                  "): the problem's variables)");
    const auto xv = xa.values<double>();
    std::vector<double> row(static_cast<size_t>(x_dim));
    for (size_t i = 0; i < inst.size(); ++i) {
      for (int k = 0; k < x_dim; ++k) {
        row[size_t(k)] = xv[i * size_t(x_dim) + size_t(k)];
        if (!std::isfinite(row[size_t(k)])) throw Error(base + ".solutions.npz: x[" + std::to_string(i) + "] has a non-finite value");
      }
      for (double v : row) x.push_back(float(v));
    }
    for (std::int32_t i : inst) {
      if (i < first || i >= first + count) throw Error(base + ".solutions.npz: instance index " + std::to_string(i) + " is outside the shard");
      t.data.instance.push_back(int(row0 + size_t(i - first)));
    }
  }
  const std::int64_t n = std::int64_t(t.data.instance.size());
  t.data.x = nn::Tensor({n, std::max(x_dim, 1)}, std::move(x));
  t.data.tau = nn::Tensor({std::int64_t(t.scenes.size()), Tau::kChannels, Tau::kHeight, Tau::kWidth}, std::move(tau));
  return t;
}

// Moves the last k instances of `train` (with their solutions) into a held-out split.
Split hold_out_last(Split& train, std::int64_t k) {
  const std::int64_t n = train.data.instances(), keep = n - k, tau_n = train.data.tau.size() / std::max<std::int64_t>(1, n);
  const std::int64_t d = train.data.x.dim(1);
  Split held;
  held.scenes.assign(train.scenes.begin() + keep, train.scenes.end());
  train.scenes.resize(size_t(keep));
  std::vector<float> xs, tau_keep(train.data.tau.data(), train.data.tau.data() + keep * tau_n),
      tau_held(train.data.tau.data() + keep * tau_n, train.data.tau.data() + n * tau_n);
  std::vector<int> inst;
  for (std::int64_t i = 0; i < train.data.size(); ++i)
    if (train.data.instance[size_t(i)] < keep) {
      inst.push_back(train.data.instance[size_t(i)]);
      xs.insert(xs.end(), train.data.x.data() + i * d, train.data.x.data() + (i + 1) * d);
    }
  const std::int64_t rows = std::int64_t(inst.size());
  train.data.x = dgcs::nn::Tensor({rows, d}, std::move(xs));
  train.data.instance = std::move(inst);
  dgcs::nn::Shape ts = train.data.tau.shape();
  ts[0] = keep;
  train.data.tau = dgcs::nn::Tensor(ts, std::move(tau_keep));
  ts[0] = k;
  held.data.tau = dgcs::nn::Tensor(ts, std::move(tau_held));
  return held;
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

// One CSV row: the step's losses (nan on row 0, before training) and the held-out metric (nan
// on the steps without an evaluation).
std::string csv_row(long long step, const dgcs::nn::GanStepLog* l, const dgcs::nn::HeldOutMetric* h) {
  char a[512] = "nan,nan,nan,nan,nan,nan,nan,nan", b[128] = "nan,nan,nan";
  if (l)
    std::snprintf(a, sizeof a, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", l->critic.loss, l->critic.d_real, l->critic.d_fake, l->critic.gp,
                  l->critic.grad_norm, l->gen_loss, l->gen_adversarial, l->gen_analytic);
  if (h) std::snprintf(b, sizeof b, "%.9g,%.9g,%.9g", h->mean_sq, h->median_max_violation, h->feasible_fraction);
  return std::to_string(step) + "," + a + "," + b + "\n";
}
constexpr const char* kCsvHeader =
    "step,critic_loss,d_real,d_fake,gp,grad_norm,gen_loss,gen_adversarial,gen_analytic,heldout_mean_sq,heldout_median_max_violation,"
    "heldout_feasible\n";

// The loss log as a picture: five panels stacked, each over its own range (no labels: the CSV has
// the numbers), x = the CSV row: critic loss (red), generator adversarial term (blue), the training
// batches' analytic term (green), the held-out mean ||phi||^2 (purple) and median max violation
// (orange), the last two drawn through their evaluation steps only.
void plot_losses(const std::string& path, const std::string& csv) {
  constexpr int kPanels = 5;
  const int columns[kPanels] = {1, 7, 8, 9, 10};
  std::vector<std::vector<double>> series(kPanels);
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::istringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) v.push_back(std::strtod(cell.c_str(), nullptr));
    if (v.size() < 9) continue;
    v.resize(12, std::nan(""));
    for (int k = 0; k < kPanels; ++k) series[size_t(k)].push_back(v[size_t(columns[k])]);
  }
  const int W = 640, P = 160, H = kPanels * P;
  std::vector<std::uint8_t> px(size_t(W) * H * 3, 255);
  auto put = [&](int x, int y, const std::uint8_t* c) {
    if (x < 0 || x >= W || y < 0 || y >= H) return;
    std::uint8_t* q = &px[(size_t(y) * W + size_t(x)) * 3];
    q[0] = c[0]; q[1] = c[1]; q[2] = c[2];
  };
  const std::uint8_t colors[kPanels][3] = {{200, 30, 30}, {30, 60, 200}, {20, 150, 40}, {130, 40, 170}, {230, 120, 0}},
                     frame[3] = {160, 160, 160};
  for (int k = 0; k < kPanels; ++k) {
    const int top = k * P + 6, bottom = (k + 1) * P - 6, left = 6, right = W - 7;
    for (int x = left; x <= right; ++x) { put(x, top, frame); put(x, bottom, frame); }
    for (int y = top; y <= bottom; ++y) { put(left, y, frame); put(right, y, frame); }
    const auto& v = series[size_t(k)];
    double lo = 0, hi = 0;
    bool any = false;
    for (double a : v)
      if (std::isfinite(a)) { lo = any ? std::min(lo, a) : a; hi = any ? std::max(hi, a) : a; any = true; }
    if (!any) continue;
    if (hi - lo < 1e-12) { lo -= 1; hi += 1; }
    int px_prev = -1, py_prev = -1;
    for (size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i])) continue;
      const int x = left + 2 + int(double(right - left - 4) * (v.size() > 1 ? double(i) / double(v.size() - 1) : 0.5));
      const int y = bottom - 2 - int(double(bottom - top - 4) * (v[i] - lo) / (hi - lo));
      if (px_prev >= 0) {
        const int steps = std::max(std::abs(x - px_prev), std::abs(y - py_prev));
        for (int t = 0; t <= steps; ++t)
          put(px_prev + (x - px_prev) * t / std::max(steps, 1), py_prev + (y - py_prev) * t / std::max(steps, 1), colors[k]);
      } else {
        put(x, y, colors[k]);
      }
      if (k >= 3)  // the sparse held-out points, as dots
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) put(x + dx, y + dy, colors[k]);
      px_prev = x;
      py_prev = y;
    }
  }
  dgcs::write_png(path, W, H, 3, px.data());
}

// A path we are about to write: its folder must exist and be writable, and it must not be a folder.
void check_writable(const std::string& option, const std::string& p) {
  using dgcs::Error;
  if (p.empty()) throw dgcs::cli::UsageError{option + ": an empty path"};
  const fs::path parent = fs::path(p).parent_path().empty() ? fs::path(".") : fs::path(p).parent_path();
  if (!fs::is_directory(parent)) throw Error(option + " '" + p + "': the folder '" + parent.string() + "' does not exist");
  if (fs::is_directory(p)) throw Error(option + " '" + p + "': is a folder");
  if (::access(parent.c_str(), W_OK) != 0) throw Error(option + " '" + p + "': the folder '" + parent.string() + "' is not writable");
}

int run_train(const std::vector<std::string>& argv) {
  using namespace dgcs;
  Args args(argv, {"data", "model", "beta", "device", "out", "steps", "batch", "seed", "log", "plot", "save-every", "print-every",
                   "z-dim", "encoder-channels", "feature-dim", "hidden", "critic-steps", "eval-every", "eval-scenes", "eval-seeds",
                   "threads", "critic-input", "row-scales"});
  args.expect_positional(0, "no positional argument");
  const std::string data_dir = args.require("data");
  const std::string out = args.require("out");
  const std::string model_kind = args.get("model").value_or("joint");
  if (model_kind == "factored") throw Error("--model factored: factored training not implemented yet");
  if (model_kind != "joint") throw UsageError{"--model must be joint (factored: not implemented yet), got '" + model_kind + "'"};
  const std::string critic_input = args.get("critic-input").value_or("standard");
  if (critic_input != "standard" && critic_input != "identity")
    throw UsageError{"--critic-input must be standard or identity, got '" + critic_input + "'"};
  const std::string device = args.get("device").value_or("cpu");
  if (device == "cuda") throw Error("--device cuda: cuda training not implemented yet");
  if (device != "cpu") throw UsageError{"--device must be cpu (cuda training not implemented yet), got '" + device + "'"};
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
  const Manifest manifest = load_manifest(data_dir);
  const TaskSpec& task = task_spec(manifest.task);
  Split split = load_split(data_dir, manifest, "train", 0);
  if (split.scenes.empty()) throw Error(data_dir + ": the dataset has no committed train shard");
  const int x_dim = int(split.data.x.dim(1));
  if (!manifest.j.value("complete", false))
    std::fprintf(stderr, "dgcs train: warning: %s is not complete; training on its committed shards\n", data_dir.c_str());
  Split held;
  std::string held_from;
  if (eval_scenes > 0) {
    Split test = load_split(data_dir, manifest, "test", x_dim);
    if (test.data.instances() > 0) {
      const std::int64_t k = std::min<std::int64_t>(eval_scenes, test.data.instances());
      held = hold_out_last(test, test.data.instances() - k);  // the last (n - k) ...
      std::swap(held, test);                                  // ... so `held` is the first k
      held_from = "the first " + std::to_string(k) + " scenes of the test split";
    } else {
      if (split.data.instances() <= eval_scenes)
        throw Error(data_dir + ": no test split, and its " + std::to_string(split.data.instances()) +
                    " train instances are too few to hold out --eval-scenes " + std::to_string(eval_scenes) +
                    " and train on the rest (use fewer, or --eval-scenes 0 for no held-out metric)");
      held = hold_out_last(split, eval_scenes);
      held_from = "the last " + std::to_string(eval_scenes) + " train instances (no test split), held out of training";
    }
  }
  if (split.data.size() == 0) throw Error(data_dir + ": the train split holds no solution");

  const TaskProblems problems(task, split.scenes);
  const TaskProblems held_problems(task, held.scenes);
  const Problem& problem0 = problems.problem(0);
  const cpu::CpuBackend constraint_backend{int(threads)};
  BatchOptions batch_options;
  batch_options.unit_scales = config.unit_row_scales;
  const std::unique_ptr<ProblemBatch> phi = constraint_backend.prepare(problems.problems, batch_options);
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

  cpu::CpuNnBackend backend;
  std::unique_ptr<nn::GanTrainer> trainer;
  std::string csv = kCsvHeader;
  if (fs::exists(out)) {
    nn::Checkpoint ck;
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
    trainer = std::make_unique<nn::GanTrainer>(ck, backend, split.data, phi.get());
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
    trainer = std::make_unique<nn::GanTrainer>(model, config, backend, split.data, phi.get());
  }
  std::fprintf(stderr,
               "dgcs train: %s, %lld solutions of %zu instances from %s, critic input %s%s, joint model (%lld + %lld "
               "parameters), beta %g, batch %d, cpu, %lld thread(s)\n",
               task.name().c_str(), (long long)split.data.size(), split.scenes.size(), data_dir.c_str(), critic_input.c_str(),
               critic_input == "identity" ? (" (" + std::to_string(split.flipped) + " quaternion signs flipped to w >= 0)").c_str() : "",
               (long long)nn::conditional_param_count(model.generator), (long long)nn::conditional_param_count(model.critic), config.beta,
               config.batch, threads);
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
  while (trainer->iteration() < steps) {
    const nn::GanStepLog l = trainer->step();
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
  save();
  std::fprintf(stderr, "dgcs train: wrote %s%s%s%s%s\n", out.c_str(), log ? ", " : "", log ? log->c_str() : "", plot ? ", " : "",
               plot ? plot->c_str() : "");
  return 0;
}

const bool registered = dgcs::cli::register_command(
    {"train", "train the generative model on a dataset's train split (CPU)",
     "dgcs train --data DIR --out M.safetensors [--model joint] [--beta B] [--device cpu] [--steps N]\n"
     "       [--batch B] [--seed S] [--log L.csv [--plot P.png]] [--save-every K] [--print-every K] [--critic-steps C]\n"
     "       [--z-dim Z] [--encoder-channels C1,C2,..] [--feature-dim F] [--hidden H1,H2,..]\n"
     "       [--eval-every K] [--eval-scenes S] [--eval-seeds N] [--threads T] [--critic-input standard|identity]\n"
     "       [--row-scales rows|unit]\n"
     "  defaults: --model joint, --beta 0, --device cpu, --steps 1000, --batch 64, --seed 0, --save-every 100,\n"
     "  --critic-steps 5, the docs/nn.md architecture, --threads = online CPUs (the same bits for any count),\n"
     "  --critic-input standard (the critic sees positions, rotations, joints and bases standardized, docs/nn.md;\n"
     "  identity: x as it is, quaternions made w >= 0), --row-scales rows (the analytic term's rows scaled by their\n"
     "  unit, docs/constraints.md; unit: every scale 1). Any task's dataset (pick-place, handover, assembly).\n"
     "  Held-out metric (docs/nn.md) at step 0 and every K steps (default steps / 20; 0: never) on S scenes\n"
     "  (default 8: the test split's first, else the last S train instances, then not trained on), N seeds each\n"
     "  (default 16), into the log's heldout_* columns. An existing --out with the same settings is resumed.",
     run_train});

}  // namespace
