// `dgcs train --data DIR --out M.safetensors [--model joint] [--beta B] [--device cpu] [--steps N]
//  [--batch B] [--seed S] [--log L.csv] [size options]`: trains the joint generative model (eq. (6),
// beta times the analytic Pick-and-Place term) on a dataset's train split (docs/dataset-format.md)
// with the CPU reference backend; resumes from --out when it holds a run of the same settings.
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

#include <nlohmann/json.hpp>

#include "cli.h"
#include "dgcs/cpu/nn_backend.h"
#include "dgcs/dataset/dataset.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/png.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/tau.h"

namespace {

using dgcs::cli::Args;
using dgcs::cli::UsageError;
using nlohmann::json;
namespace fs = std::filesystem;

// The train split of a dataset: every scene, its tau and its solutions.
struct TrainSplit {
  std::vector<dgcs::Scene> scenes;
  dgcs::nn::GanDataset data;
};

const std::string& npz_entry(const dgcs::NpzFile& z, const std::string& name, const std::string& path) {
  const std::string* e = z.find(name);
  if (!e) throw dgcs::Error(path + ": no entry '" + name + "'");
  return *e;
}

TrainSplit load_train_split(const std::string& dir) {
  using namespace dgcs;
  if (!fs::is_directory(dir)) throw Error("--data '" + dir + "': no such folder");
  const std::string mpath = (fs::path(dir) / "manifest.json").string();
  if (!fs::exists(mpath)) throw Error("--data '" + dir + "': no manifest.json (not a dgcs dataset)");
  json manifest;
  try {
    manifest = json::parse(read_file(mpath));
  } catch (const json::exception& e) {
    throw Error(mpath + ": not JSON (" + e.what() + ")");
  }
  if (manifest.value("format", std::string()) != "dgcs-dataset") throw Error(mpath + ": not a dgcs dataset manifest");
  if (manifest.contains("spec") && manifest["spec"].value("task", std::string("pick-place")) != "pick-place")
    throw Error(mpath + ": dgcs train knows the pick-place task only");
  std::vector<json> shards;
  for (const auto& r : manifest.at("shards"))
    if (r.at("split").get<std::string>() == "train") shards.push_back(r);
  std::sort(shards.begin(), shards.end(), [](const json& a, const json& b) { return a.at("shard").get<int>() < b.at("shard").get<int>(); });
  if (shards.empty()) throw Error(dir + ": the dataset has no committed train shard");
  if (!manifest.value("complete", false))
    std::fprintf(stderr, "dgcs train: warning: %s is not complete; training on its %zu committed train shard(s)\n", dir.c_str(), shards.size());

  TrainSplit t;
  std::vector<float> tau, x;
  for (const auto& r : shards) {
    const int shard = r.at("shard").get<int>();
    const std::string why = verify_shard(dir, "train", shard);
    if (!why.empty()) throw Error("train shard " + std::to_string(shard) + " fails its checksums: " + why);
    char name[64];
    std::snprintf(name, sizeof name, "shard-%05d", shard);
    const std::string base = (fs::path(dir) / "train" / name).string();
    const long long first = r.at("first_instance").get<long long>();
    const long long count = r.at("instances").get<long long>();
    const json scenes_j = json::parse(read_file(base + ".scenes.json"));
    if ((long long)scenes_j.size() != count) throw Error(base + ".scenes.json: " + std::to_string(scenes_j.size()) + " scenes, the record says " + std::to_string(count));
    const size_t row0 = t.scenes.size();
    for (const auto& sj : scenes_j) t.scenes.push_back(parse_scene_json(sj.dump()));
    const NpyArray ta = load_npy(base + ".tau.npy");
    if (ta.shape.size() != 4 || (long long)ta.shape[0] != count) throw Error(base + ".tau.npy: wrong shape");
    const auto tv = ta.values<float>();
    tau.insert(tau.end(), tv.begin(), tv.end());
    const NpzFile z = read_npz(base + ".solutions.npz");
    const NpyArray xa = decode_npy(npz_entry(z, "x", base + ".solutions.npz"));
    const auto inst = decode_npy(npz_entry(z, "instance", base + ".solutions.npz")).values<std::int32_t>();
    if (xa.shape.size() != 2 || xa.shape[0] != inst.size()) throw Error(base + ".solutions.npz: x has the wrong shape");
    const auto xv = xa.values<double>();
    for (double v : xv) x.push_back(float(v));
    for (std::int32_t i : inst) {
      if (i < first || i >= first + count) throw Error(base + ".solutions.npz: instance index " + std::to_string(i) + " is outside the shard");
      t.data.instance.push_back(int(row0 + size_t(i - first)));
    }
  }
  const std::int64_t n = std::int64_t(t.data.instance.size());
  if (n == 0) throw Error(dir + ": the train split holds no solution");
  const std::int64_t inst_n = std::int64_t(t.scenes.size());
  const std::int64_t xdim = std::int64_t(x.size()) / n;
  t.data.x = nn::Tensor({n, xdim}, std::move(x));
  t.data.tau = nn::Tensor({inst_n, Tau::kChannels, Tau::kHeight, Tau::kWidth}, std::move(tau));
  return t;
}

// beta's term for Pick-and-Place: ||phi(x; scene of the instance)||^2 from each instance's problem.
class PickPlaceTerm final : public dgcs::nn::AnalyticTerm {
 public:
  explicit PickPlaceTerm(const std::vector<dgcs::Scene>& scenes) {
    for (const auto& s : scenes) problems_.push_back(std::make_unique<dgcs::PickPlaceProblem>(s));
  }
  const dgcs::PickPlaceProblem& problem(size_t i) const { return *problems_[i]; }
  void evaluate(const float* x, const int* instance, int batch, float* sq, float* grad) const override {
    const int n = problems_[0]->num_variables();
    std::vector<double> xd(static_cast<size_t>(n)), gd(static_cast<size_t>(n));
    for (int b = 0; b < batch; ++b) {
      for (int k = 0; k < n; ++k) xd[size_t(k)] = x[size_t(b) * n + k];
      sq[b] = float(dgcs::nn::problem_violation_sq(*problems_[size_t(instance[b])], xd.data(), gd.data()));
      for (int k = 0; k < n; ++k) grad[size_t(b) * n + k] = float(gd[size_t(k)]);
    }
  }

 private:
  std::vector<std::unique_ptr<dgcs::PickPlaceProblem>> problems_;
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

std::string csv_row(const dgcs::nn::GanStepLog& l) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%lld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", (long long)l.iteration, l.critic.loss,
                l.critic.d_real, l.critic.d_fake, l.critic.gp, l.critic.grad_norm, l.gen_loss, l.gen_adversarial, l.gen_analytic);
  return buf;
}
constexpr const char* kCsvHeader = "step,critic_loss,d_real,d_fake,gp,grad_norm,gen_loss,gen_adversarial,gen_analytic\n";

// The loss log as a picture: three panels stacked (critic loss red, generator adversarial term
// blue, analytic term green), each over its own range (no labels: the CSV has the numbers).
void plot_losses(const std::string& path, const std::string& csv) {
  std::vector<std::vector<double>> series(3);
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::istringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) v.push_back(std::strtod(cell.c_str(), nullptr));
    if (v.size() < 9) continue;
    series[0].push_back(v[1]);
    series[1].push_back(v[7]);
    series[2].push_back(v[8]);
  }
  const int W = 640, P = 160, H = 3 * P;
  std::vector<std::uint8_t> px(size_t(W) * H * 3, 255);
  auto put = [&](int x, int y, const std::uint8_t* c) {
    if (x < 0 || x >= W || y < 0 || y >= H) return;
    std::uint8_t* q = &px[(size_t(y) * W + size_t(x)) * 3];
    q[0] = c[0]; q[1] = c[1]; q[2] = c[2];
  };
  const std::uint8_t colors[3][3] = {{200, 30, 30}, {30, 60, 200}, {20, 150, 40}}, frame[3] = {160, 160, 160};
  for (int k = 0; k < 3; ++k) {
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
      px_prev = x;
      py_prev = y;
    }
  }
  dgcs::write_png(path, W, H, 3, px.data());
}

int run_train(const std::vector<std::string>& argv) {
  using namespace dgcs;
  Args args(argv, {"data", "model", "beta", "device", "out", "steps", "batch", "seed", "log", "plot", "save-every", "print-every",
                   "z-dim", "encoder-channels", "feature-dim", "hidden", "critic-steps"});
  args.expect_positional(0, "no positional argument");
  const std::string data_dir = args.require("data");
  const std::string out = args.require("out");
  const std::string model_kind = args.get("model").value_or("joint");
  if (model_kind == "factored") throw Error("--model factored: factored training not implemented yet");
  if (model_kind != "joint") throw UsageError{"--model must be joint (factored: not implemented yet), got '" + model_kind + "'"};
  const std::string device = args.get("device").value_or("cpu");
  if (device == "cuda") throw Error("--device cuda: cuda training not implemented yet");
  if (device != "cpu") throw UsageError{"--device must be cpu (cuda training not implemented yet), got '" + device + "'"};
  const long long steps = cli::parse_int(args.get("steps").value_or("1000"), "--steps");
  if (steps < 1 || steps > 100000000) throw UsageError{"--steps must be in 1 .. 1e8"};
  const long long save_every = cli::parse_int(args.get("save-every").value_or("100"), "--save-every");
  if (save_every < 1) throw UsageError{"--save-every must be >= 1"};
  const long long print_every = cli::parse_int(args.get("print-every").value_or(std::to_string(std::max(1LL, steps / 20))), "--print-every");
  if (print_every < 1) throw UsageError{"--print-every must be >= 1"};
  const long long seed = cli::parse_int(args.get("seed").value_or("0"), "--seed");
  if (seed < 0) throw UsageError{"--seed must be >= 0"};
  nn::GanTrainConfig config;
  config.seed = std::uint64_t(seed);
  config.batch = int(cli::parse_int(args.get("batch").value_or("64"), "--batch"));
  config.beta = cli::parse_double(args.get("beta").value_or("0"), "--beta");
  if (auto c = args.get("critic-steps")) config.critic_steps = int(cli::parse_int(*c, "--critic-steps"));
  try {
    nn::validate_train_config(config);
  } catch (const Error& e) {
    throw UsageError{e.what()};
  }
  nn::GanModelConfig mc;
  if (auto v = args.get("z-dim")) mc.z_dim = int(cli::parse_int(*v, "--z-dim"));
  if (auto v = args.get("encoder-channels")) mc.encoder_channels = parse_int_list(*v, "--encoder-channels");
  if (auto v = args.get("feature-dim")) mc.feature_dim = int(cli::parse_int(*v, "--feature-dim"));
  if (auto v = args.get("hidden")) mc.generator_hidden = mc.critic_hidden = parse_int_list(*v, "--hidden");
  if (mc.z_dim < 1 || mc.feature_dim < 1) throw UsageError{"--z-dim and --feature-dim must be >= 1"};
  if (mc.encoder_channels.empty()) throw UsageError{"--encoder-channels: tau is an image, the model needs an encoder"};
  const auto log = args.get("log");
  const auto plot = args.get("plot");
  if (plot && !log) throw UsageError{"--plot P.png draws the loss log: it needs --log L.csv"};
  for (const std::string& p : {out, log.value_or(std::string()), plot.value_or(std::string())}) {
    const fs::path parent = fs::path(p).parent_path();
    if (!p.empty() && !parent.empty() && !fs::is_directory(parent)) throw Error("'" + p + "': the folder '" + parent.string() + "' does not exist");
  }

  const TrainSplit split = load_train_split(data_dir);
  const PickPlaceTerm phi(split.scenes);
  const PickPlaceProblem& problem0 = phi.problem(0);
  if (split.data.x.dim(1) != problem0.num_variables())
    throw Error(data_dir + ": solutions have " + std::to_string(split.data.x.dim(1)) + " values, the problem " + std::to_string(problem0.num_variables()));
  mc.x_dim = problem0.num_variables();
  mc.tau_shape = {Tau::kChannels, Tau::kHeight, Tau::kWidth};
  mc.head = nn::head_for_variables(problem0.variables(), problem0.lower(), problem0.upper());
  const nn::GanModel model = nn::make_gan_model(mc);
  split.data.validate(model);

  cpu::CpuNnBackend backend;
  std::unique_ptr<nn::GanTrainer> trainer;
  std::string csv = kCsvHeader;
  if (fs::exists(out)) {
    const nn::Checkpoint ck = nn::load_checkpoint(out);
    nn::check_checkpoint_matches(ck, problem0.task(), problem0.variables());
    if (!ck.has_training_state) throw Error(out + ": a model without training state; cannot resume (choose another --out)");
    if (nn::model_to_json(ck.model) != nn::model_to_json(model))
      throw Error(out + ": holds a run of another architecture (size options or dataset bounds differ); cannot resume (use the same options or another --out)");
    if (nn::train_config_to_json(ck.config) != nn::train_config_to_json(config))
      throw Error(out + ": holds a run of other training settings (" + nn::train_config_to_json(ck.config) +
                  "); cannot resume (use the same --beta/--batch/--seed/--critic-steps or another --out)");
    if (ck.iteration > steps) throw Error(out + ": already at step " + std::to_string(ck.iteration) + ", beyond --steps " + std::to_string(steps));
    trainer = std::make_unique<nn::GanTrainer>(ck, backend, split.data, &phi);
    // keep the earlier log rows up to the resumed step
    if (log && fs::exists(*log)) {
      std::istringstream in(read_file(*log));
      std::string line;
      std::getline(in, line);
      while (std::getline(in, line))
        if (!line.empty() && std::stoll(line) <= ck.iteration) csv += line + "\n";
    }
    std::fprintf(stderr, "dgcs train: resuming %s at step %lld of %lld\n", out.c_str(), (long long)ck.iteration, steps);
  } else {
    trainer = std::make_unique<nn::GanTrainer>(model, config, backend, split.data, &phi);
  }
  std::fprintf(stderr, "dgcs train: %lld solutions of %zu instances from %s, joint model (%lld + %lld parameters), beta %g, batch %d, cpu\n",
               (long long)split.data.size(), split.scenes.size(), data_dir.c_str(),
               (long long)nn::conditional_param_count(model.generator), (long long)nn::conditional_param_count(model.critic),
               config.beta, config.batch);

  auto save = [&]() {
    nn::save_checkpoint(out, trainer->checkpoint(problem0.task(), problem0.variables()));
    if (log) write_file_atomic(*log, csv);
    if (plot) plot_losses(*plot, csv);
  };
  while (trainer->iteration() < steps) {
    const nn::GanStepLog l = trainer->step();
    csv += csv_row(l);
    if (l.iteration % print_every == 0 || l.iteration == steps)
      std::fprintf(stderr, "step %lld/%lld  critic %.4g (gp %.4g)  gen %.4g (adv %.4g, analytic %.4g)\n", (long long)l.iteration, steps,
                   l.critic.loss, l.critic.gp, l.gen_loss, l.gen_adversarial, l.gen_analytic);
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
     "  defaults: --model joint, --beta 0, --device cpu, --steps 1000, --batch 64, --seed 0, --save-every 100,\n"
     "  --critic-steps 5, the docs/nn.md architecture. An existing --out with the same settings is resumed.",
     run_train});

}  // namespace
