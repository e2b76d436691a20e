// `dgcs model strip --in CK.safetensors --out M.safetensors`: the model of a training checkpoint
// without its optimizer state (Adam's moments, about 2/3 of the file): what a shipped model holds
// (models/). `dgcs model info M.safetensors [--json]`: its task, architecture, training settings
// and step. Both take joint and factored checkpoints (dgcs/nn/factored_checkpoint.h).
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "dgcs/error.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/factored_checkpoint.h"
#include "dgcs/nn/model.h"
#include "dgcs/nn/train_config.h"

namespace {

using dgcs::cli::Args;
using dgcs::cli::UsageError;

// load(path), its error prefixed with what and the path.
template <class Load>
auto load_as(const std::string& path, const std::string& what, Load load) {
  try {
    return load(path);
  } catch (const dgcs::Error& e) {
    throw dgcs::Error(what + " '" + path + "': not a usable dgcs checkpoint: " + e.what());
  }
}

// "joint" or "factored", from the file's format; throws naming the file.
std::string kind_of(const std::string& path, const std::string& what) {
  if (!std::filesystem::is_regular_file(path)) throw dgcs::Error(what + " '" + path + "': no such file");
  return load_as(path, what, [](const std::string& p) { return dgcs::nn::checkpoint_model_kind(p); });
}

dgcs::nn::Checkpoint load(const std::string& path, const std::string& what) {
  return load_as(path, what, [](const std::string& p) { return dgcs::nn::load_checkpoint(p); });
}
dgcs::nn::FactoredCheckpoint load_factored(const std::string& path, const std::string& what) {
  return load_as(path, what, [](const std::string& p) { return dgcs::nn::load_factored_checkpoint(p); });
}

std::size_t total_size(const std::vector<std::vector<float>>& v) {
  std::size_t n = 0;
  for (const auto& x : v) n += x.size();
  return n;
}

int run_model(const std::vector<std::string>& argv) {
  using namespace dgcs;
  if (argv.empty()) throw UsageError{"name a subcommand: strip or info"};
  const std::string sub = argv[0];
  const std::vector<std::string> rest(argv.begin() + 1, argv.end());
  if (sub == "strip") {
    Args args(rest, {"in", "out"});
    args.expect_positional(0, "no positional argument");
    const std::string in = args.require("in"), out = args.require("out");
    std::error_code ec;
    if (std::filesystem::exists(out) && std::filesystem::equivalent(in, out, ec))
      throw UsageError{"--out '" + out + "' is --in: write the stripped model to another file"};
    std::string task;
    long long step = 0;
    // the checkpoint without its optimizer state, saved atomically (either kind)
    auto strip = [&](auto ck, auto save) {
      ck.has_training_state = false;
      ck.generator_adam = {};
      ck.critic_adam = {};
      save(out, ck);
      task = ck.task, step = (long long)ck.iteration;
    };
    if (kind_of(in, "--in") == "factored")
      strip(load_factored(in, "--in"), [](const std::string& p, const nn::FactoredCheckpoint& c) { nn::save_factored_checkpoint(p, c); });
    else
      strip(load(in, "--in"), [](const std::string& p, const nn::Checkpoint& c) { nn::save_checkpoint(p, c); });
    std::printf("dgcs model strip: %s (%s, step %lld) without its optimizer state -> %s (%lld bytes)\n", in.c_str(), task.c_str(),
                step, out.c_str(), (long long)std::filesystem::file_size(out));
    return 0;
  }
  if (sub == "info") {
    Args args(rest, {}, {"json"});
    args.expect_positional(1, "one model file");
    const std::string path = args.positional()[0];
    if (kind_of(path, "model") == "factored") {
      const nn::FactoredCheckpoint ck = load_factored(path, "model");
      nlohmann::json factors = nlohmann::json::array();
      for (std::size_t k = 0; k < ck.model.factors.size(); ++k) {
        const nn::FactorNet& f = ck.model.factors[k];
        factors.push_back({{"variable", f.variable}, {"parents", f.parents}, {"channels", f.channels}, {"beta", f.beta},
                           {"generator_parameters", ck.generator[k].size()}, {"critic_parameters", ck.critic[k].size()}});
      }
      const std::size_t ng = total_size(ck.generator), nd = total_size(ck.critic);
      nlohmann::json j = {{"file", path},
                          {"model", "factored"},
                          {"task", ck.task},
                          {"iteration", ck.iteration},
                          {"training_state", ck.has_training_state},
                          {"generator_parameters", ng},
                          {"critic_parameters", nd},
                          {"factors", factors},
                          {"architecture", nlohmann::json::parse(nn::factored_model_to_json(ck.model))},
                          {"training_config", nlohmann::json::parse(nn::train_config_to_json(ck.config))}};
      if (args.flag("json")) {
        std::printf("%s\n", j.dump(2).c_str());
      } else {
        std::printf("%s: task %s, factored model (%zu factors), step %lld, %zu + %zu parameters%s\n", path.c_str(), ck.task.c_str(),
                    ck.model.factors.size(), (long long)ck.iteration, ng, nd, ck.has_training_state ? ", with optimizer state" : "");
        for (const auto& f : factors) std::printf("  factor %s\n", f.dump().c_str());
        std::printf("  training %s\n", nn::train_config_to_json(ck.config).c_str());
      }
      return 0;
    }
    const nn::Checkpoint ck = load(path, "model");
    nlohmann::json j = {{"file", path},
                        {"model", "joint"},
                        {"task", ck.task},
                        {"iteration", ck.iteration},
                        {"training_state", ck.has_training_state},
                        {"generator_parameters", ck.generator.size()},
                        {"critic_parameters", ck.critic.size()},
                        {"architecture", nlohmann::json::parse(nn::model_to_json(ck.model))},
                        {"training_config", nlohmann::json::parse(nn::train_config_to_json(ck.config))}};
    if (args.flag("json")) {
      std::printf("%s\n", j.dump(2).c_str());
    } else {
      std::printf("%s: task %s, step %lld, %zu + %zu parameters%s\n  architecture %s\n  training %s\n", path.c_str(), ck.task.c_str(),
                  (long long)ck.iteration, ck.generator.size(), ck.critic.size(), ck.has_training_state ? ", with optimizer state" : "",
                  nn::model_to_json(ck.model).c_str(), nn::train_config_to_json(ck.config).c_str());
    }
    return 0;
  }
  throw UsageError{"unknown subcommand '" + sub + "' (strip or info)"};
}

const bool registered = dgcs::cli::register_command(
    {"model", "a trained model file: strip the optimizer state, or print what it holds",
     "dgcs model strip --in CK.safetensors --out M.safetensors\n"
     "dgcs model info M.safetensors [--json]\n"
     "  strip: the model without Adam's state (sampling needs only the networks); it keeps its step count and cannot be resumed.",
     run_model});

}  // namespace
