#include <cerrno>
#include <cstdlib>
#include <cmath>
#include <nlohmann/json.hpp>

#include "dgcs/error.h"
#include "nn_json_error.h"
#include "dgcs/nn/train_config.h"

namespace dgcs::nn {

namespace {

using json = nlohmann::json;


json adam_to_json(const AdamConfig& a) {
  return json{{"lr", a.lr}, {"beta1", a.beta1}, {"beta2", a.beta2}, {"eps", a.eps}};
}

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw Error("training_config." + path + ": " + what); }

void only(const json& j, const std::string& path, std::initializer_list<const char*> keys) {
  if (!j.is_object()) fail(path, "expected an object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (const char* k : keys) known = known || it.key() == k;
    if (!known) fail(path.empty() ? it.key() : path + "." + it.key(), "unknown field");
  }
  for (const char* k : keys)
    if (!j.contains(k)) fail(path.empty() ? std::string(k) : path + "." + k, "missing");
}

double num(const json& j, const std::string& path) {
  if (!j.is_number()) fail(path, "expected a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "must be finite");
  return v;
}

std::int64_t integer(const json& j, const std::string& path) {
  if (!j.is_number_integer()) fail(path, "expected an integer");
  if (j.is_number_unsigned() && j.get<std::uint64_t>() > std::uint64_t(1) << 31) fail(path, "too large");
  const std::int64_t v = j.get<std::int64_t>();
  if (v < -(std::int64_t(1) << 31)) fail(path, "too small");
  return v;
}

AdamConfig adam_from_json(const json& j, const std::string& path) {
  only(j, path, {"lr", "beta1", "beta2", "eps"});
  AdamConfig a;
  a.lr = num(j["lr"], path + ".lr");
  a.beta1 = num(j["beta1"], path + ".beta1");
  a.beta2 = num(j["beta2"], path + ".beta2");
  a.eps = num(j["eps"], path + ".eps");
  return a;
}

void check_adam(const AdamConfig& a, const std::string& path) {
  if (!(a.lr > 0 && a.lr < 1)) fail(path + ".lr", "must be in (0, 1)");
  if (!(a.beta1 >= 0 && a.beta1 < 1)) fail(path + ".beta1", "must be in [0, 1)");
  if (!(a.beta2 >= 0 && a.beta2 < 1)) fail(path + ".beta2", "must be in [0, 1)");
  if (!(a.eps > 0 && a.eps < 1)) fail(path + ".eps", "must be in (0, 1)");
}

}  // namespace

std::string train_config_to_json(const GanTrainConfig& c) {
  json j{{"batch", c.batch},
         {"critic_steps", c.critic_steps},
         {"lambda_gp", c.lambda_gp},
         {"beta", c.beta},
         {"adversarial_weight", c.adversarial_weight},
         {"adam_generator", adam_to_json(c.adam_generator)},
         {"adam_critic", adam_to_json(c.adam_critic)},
         // A string: JSON readers (Python's included) keep 64-bit integers exactly only as text.
         {"seed", std::to_string(c.seed)}};
  if (c.unit_row_scales) j["unit_row_scales"] = true;
  if (c.bound_weight != 0) j["bound_weight"] = c.bound_weight;
  if (c.sampled_parents_from != 0) j["sampled_parents_from"] = c.sampled_parents_from;
  if (c.canonical_object_frames) j["object_frames"] = "canonical";
  return j.dump();
}

GanTrainConfig train_config_from_json(const std::string& text) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw Error(std::string("training_config: ") + json_error(e));
  }
  if (!j.is_object()) throw Error("training_config: expected an object");
  GanTrainConfig c;
  if (j.contains("unit_row_scales")) {  // absent: false (checkpoints before the row scales)
    if (!j["unit_row_scales"].is_boolean()) fail("unit_row_scales", "expected a boolean");
    c.unit_row_scales = j["unit_row_scales"].get<bool>();
    j.erase("unit_row_scales");
  }
  if (j.contains("bound_weight")) {  // absent: 0 (checkpoints before the bound rows)
    c.bound_weight = num(j["bound_weight"], "bound_weight");
    j.erase("bound_weight");
  }
  if (j.contains("sampled_parents_from")) {  // absent: 0 (never; checkpoints before the second phase)
    c.sampled_parents_from = integer(j["sampled_parents_from"], "sampled_parents_from");
    j.erase("sampled_parents_from");
  }
  if (j.contains("object_frames")) {  // absent: the scenes' frames (checkpoints before the canonical frames)
    if (!j["object_frames"].is_string() || (j["object_frames"] != "canonical" && j["object_frames"] != "scene"))
      fail("object_frames", "expected \"canonical\" or \"scene\"");
    c.canonical_object_frames = j["object_frames"] == "canonical";
    j.erase("object_frames");
  }
  only(j, "", {"batch", "critic_steps", "lambda_gp", "beta", "adversarial_weight", "adam_generator", "adam_critic", "seed"});
  c.batch = int(integer(j["batch"], "batch"));
  c.critic_steps = int(integer(j["critic_steps"], "critic_steps"));
  c.lambda_gp = num(j["lambda_gp"], "lambda_gp");
  c.beta = num(j["beta"], "beta");
  c.adversarial_weight = num(j["adversarial_weight"], "adversarial_weight");
  c.adam_generator = adam_from_json(j["adam_generator"], "adam_generator");
  c.adam_critic = adam_from_json(j["adam_critic"], "adam_critic");
  if (!j["seed"].is_string()) fail("seed", "expected a decimal string");
  const std::string s = j["seed"].get<std::string>();
  if (s.empty() || s.size() > 20 || s.find_first_not_of("0123456789") != std::string::npos) fail("seed", "expected a decimal string");
  errno = 0;
  const unsigned long long v = std::strtoull(s.c_str(), nullptr, 10);
  if (errno != 0 || std::to_string(v) != s) fail("seed", "not a 64-bit unsigned integer");
  c.seed = v;
  validate_train_config(c);
  return c;
}

void validate_train_config(const GanTrainConfig& c) {
  if (c.batch < 1 || c.batch > (1 << 20)) fail("batch", "must be in [1, 2^20]");
  if (c.critic_steps < 0 || c.critic_steps > 60) fail("critic_steps", "must be in [0, 60]");
  if (!(c.lambda_gp >= 0 && std::isfinite(c.lambda_gp))) fail("lambda_gp", "must be finite and >= 0");
  if (!(c.beta >= 0 && std::isfinite(c.beta))) fail("beta", "must be finite and >= 0");
  if (!(c.adversarial_weight >= 0 && std::isfinite(c.adversarial_weight))) fail("adversarial_weight", "must be finite and >= 0");
  if (!(c.bound_weight >= 0 && std::isfinite(c.bound_weight))) fail("bound_weight", "must be finite and >= 0");
  if (c.sampled_parents_from < 0) fail("sampled_parents_from", "must be >= 0 (0: never)");
  if (c.adversarial_weight > 0 && c.critic_steps < 1) fail("critic_steps", "must be >= 1 when adversarial_weight > 0");
  check_adam(c.adam_generator, "adam_generator");
  check_adam(c.adam_critic, "adam_critic");
}

}  // namespace dgcs::nn
