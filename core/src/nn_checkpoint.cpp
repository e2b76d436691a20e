#include "dgcs/nn/checkpoint.h"

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "dgcs/error.h"
#include "nn_json_error.h"
#include "nn_trained_steps.h"
#include "dgcs/io/atomic_file.h"

namespace dgcs::nn {

namespace {

using json = nlohmann::json;


std::string quoted(const std::string& s) { return json(s).dump(-1, ' ', false, json::error_handler_t::replace); }
[[noreturn]] void fail(const std::string& what) { throw Error("checkpoint: " + what); }

}  // namespace

std::string layout_to_json(const std::vector<VariableInfo>& vars) {
  json a = json::array();
  for (const VariableInfo& v : vars)
    a.push_back(json{{"name", v.name}, {"kind", v.kind}, {"meaning", v.meaning}, {"offset", v.offset}, {"size", v.size}});
  return a.dump();
}

void check_layout(const std::vector<VariableInfo>& vars, int x_dim, const std::string& where) {
  int at = 0;
  std::set<std::string> names;
  for (std::size_t i = 0; i < vars.size(); ++i) {
    const VariableInfo& v = vars[i];
    const std::string p = where + "[" + std::to_string(i) + "]";
    if (v.name.empty()) fail(p + ".name: empty");
    if (!names.insert(v.name).second) fail(p + ".name: " + quoted(v.name) + " appears twice");
    if (v.offset != at) fail(p + ".offset: " + std::to_string(v.offset) + ", expected " + std::to_string(at) + " (variables tile x in order)");
    if (v.size < 1 || v.size > x_dim - at) fail(p + ".size: " + std::to_string(v.size) + " does not fit x_dim " + std::to_string(x_dim));
    at += v.size;
  }
  if (at != x_dim) fail(where + ": the variables cover " + std::to_string(at) + " of the " + std::to_string(x_dim) + " values of x");
}

std::vector<VariableInfo> layout_from_json(const std::string& text) {
  const std::string w = "metadata.variable_layout";
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    fail(w + ": " + json_error(e));
  }
  if (!j.is_array()) fail(w + ": expected an array");
  if (j.size() > (1u << 20)) fail(w + ": too many variables");
  std::vector<VariableInfo> vars;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string p = w + "[" + std::to_string(i) + "]";
    const json& e = j[i];
    if (!e.is_object()) fail(p + ": expected an object");
    for (auto it = e.begin(); it != e.end(); ++it)
      if (it.key() != "name" && it.key() != "kind" && it.key() != "meaning" && it.key() != "offset" && it.key() != "size")
        fail(p + "." + it.key() + ": unknown field");
    VariableInfo v;
    for (const char* k : {"name", "kind", "meaning"}) {
      if (!e.contains(k) || !e[k].is_string()) fail(p + "." + k + ": missing or not a string");
    }
    for (const char* k : {"offset", "size"}) {
      if (!e.contains(k) || !e[k].is_number_unsigned() || e[k].get<std::uint64_t>() > (1u << 24))
        fail(p + "." + k + ": missing or not an integer in [0, 2^24]");
    }
    v.name = e["name"].get<std::string>();
    v.kind = e["kind"].get<std::string>();
    v.meaning = e["meaning"].get<std::string>();
    v.offset = int(e["offset"].get<std::uint64_t>());
    v.size = int(e["size"].get<std::uint64_t>());
    vars.push_back(std::move(v));
  }
  return vars;
}

namespace {

const std::string& meta(const SafetensorsFile& f, const std::string& key) {
  auto it = f.metadata.find(key);
  if (it == f.metadata.end()) fail("metadata." + key + " is missing");
  return it->second;
}

struct Expected {
  std::string name;
  Shape shape;
  std::vector<float>* dest;
  std::int64_t offset;
  bool non_negative;
};

}  // namespace

SafetensorsFile checkpoint_to_safetensors(const Checkpoint& c) {
  validate_model(c.model);
  check_layout(c.variables, c.model.x_dim, "variables");
  validate_train_config(c.config);
  const std::vector<ParamInfo> gp = conditional_params(c.model.generator), dp = conditional_params(c.model.critic);
  const std::int64_t ng = conditional_param_count(c.model.generator), nd = conditional_param_count(c.model.critic);
  if (std::int64_t(c.generator.size()) != ng)
    fail("generator: " + std::to_string(c.generator.size()) + " parameters, the architecture has " + std::to_string(ng));
  if (std::int64_t(c.critic.size()) != nd)
    fail("critic: " + std::to_string(c.critic.size()) + " parameters, the architecture has " + std::to_string(nd));
  SafetensorsFile f;
  auto add = [&](const std::string& prefix, const std::vector<ParamInfo>& ps, const std::vector<float>& buf) {
    for (const ParamInfo& p : ps) f.tensors.push_back(StTensor::from_f32(prefix + p.name, p.shape, buf.data() + p.offset));
  };
  add("generator.", gp, c.generator);
  add("critic.", dp, c.critic);
  if (c.has_training_state) {
    for (const auto* st : {&c.generator_adam, &c.critic_adam}) {
      const std::int64_t n = st == &c.generator_adam ? ng : nd;
      if (std::int64_t(st->m.size()) != n || std::int64_t(st->v.size()) != n) fail("optimizer state: moment buffers of the wrong size");
    }
    add("optimizer.generator.m.", gp, c.generator_adam.m);
    add("optimizer.generator.v.", gp, c.generator_adam.v);
    add("optimizer.critic.m.", dp, c.critic_adam.m);
    add("optimizer.critic.v.", dp, c.critic_adam.v);
    f.metadata["training_state"] = json{{"iteration", c.iteration},
                                        {"generator_adam_step", c.generator_adam.step},
                                        {"critic_adam_step", c.critic_adam.step}}.dump();
  }
  // the generator updates done, with or without the optimizer state: a stripped model keeps it
  f.metadata["trained_steps"] = std::to_string(c.iteration);
  f.metadata["format"] = kCheckpointFormat;
  f.metadata["format_version"] = std::to_string(kCheckpointFormatVersion);
  f.metadata["architecture"] = model_to_json(c.model);
  f.metadata["variable_layout"] = layout_to_json(c.variables);
  f.metadata["task"] = c.task;
  f.metadata["training_config"] = train_config_to_json(c.config);
  return f;
}

Checkpoint checkpoint_from_safetensors(const SafetensorsFile& f) {
  const std::string& format = meta(f, "format");
  if (format != kCheckpointFormat) fail("metadata.format is " + quoted(format) + ", expected \"" + kCheckpointFormat + "\"");
  const std::string& version = meta(f, "format_version");
  if (version != std::to_string(kCheckpointFormatVersion))
    fail("metadata.format_version is " + quoted(version) + "; this build reads version " + std::to_string(kCheckpointFormatVersion));
  for (const auto& kv : f.metadata)
    if (kv.first != "format" && kv.first != "format_version" && kv.first != "architecture" && kv.first != "variable_layout" &&
        kv.first != "task" && kv.first != "training_config" && kv.first != "training_state" && kv.first != "trained_steps")
      fail("metadata." + kv.first + ": unknown field");
  Checkpoint c;
  try {
    c.model = model_from_json(meta(f, "architecture"));
  } catch (const Error& e) {
    fail(std::string("metadata.") + e.what());
  }
  c.task = meta(f, "task");
  if (c.task.empty()) fail("metadata.task is empty");
  c.variables = layout_from_json(meta(f, "variable_layout"));
  check_layout(c.variables, c.model.x_dim, "metadata.variable_layout");
  try {
    c.config = train_config_from_json(meta(f, "training_config"));
  } catch (const Error& e) {
    fail(std::string("metadata.") + e.what());
  }

  auto st = f.metadata.find("training_state");
  c.has_training_state = st != f.metadata.end();
  if (c.has_training_state) {
    json j;
    try {
      j = json::parse(st->second);
    } catch (const json::exception& e) {
      fail("metadata.training_state: " + json_error(e));
    }
    if (!j.is_object()) fail("metadata.training_state: expected an object");
    for (auto it = j.begin(); it != j.end(); ++it)
      if (it.key() != "iteration" && it.key() != "generator_adam_step" && it.key() != "critic_adam_step")
        fail("metadata.training_state." + it.key() + ": unknown field");
    for (const char* k : {"iteration", "generator_adam_step", "critic_adam_step"})
      if (!j.contains(k) || !j[k].is_number_unsigned() || j[k].get<std::uint64_t>() > (std::uint64_t(1) << 53))
        fail(std::string("metadata.training_state.") + k + ": missing or not a non-negative integer");
    c.iteration = std::int64_t(j["iteration"].get<std::uint64_t>());
    c.generator_adam.step = std::int64_t(j["generator_adam_step"].get<std::uint64_t>());
    c.critic_adam.step = std::int64_t(j["critic_adam_step"].get<std::uint64_t>());
  }

  if (const std::string e = read_trained_steps(f.metadata, c.has_training_state, &c.iteration); !e.empty()) fail(e);

  // Every tensor is checked before any buffer is allocated: the sizes allocated are then those of
  // tensors present in the file, never what an architecture alone claims.
  const std::vector<ParamInfo> gp = conditional_params(c.model.generator), dp = conditional_params(c.model.critic);
  std::vector<Expected> want;
  auto expect = [&](const std::string& prefix, const std::vector<ParamInfo>& ps, std::vector<float>* dest, bool nonneg) {
    for (const ParamInfo& p : ps) want.push_back({prefix + p.name, p.shape, dest, p.offset, nonneg});
  };
  expect("generator.", gp, &c.generator, false);
  expect("critic.", dp, &c.critic, false);
  if (c.has_training_state) {
    expect("optimizer.generator.m.", gp, &c.generator_adam.m, false);
    expect("optimizer.generator.v.", gp, &c.generator_adam.v, true);
    expect("optimizer.critic.m.", dp, &c.critic_adam.m, false);
    expect("optimizer.critic.v.", dp, &c.critic_adam.v, true);
  }
  std::set<std::string> wanted;
  for (const Expected& e : want) wanted.insert(e.name);
  for (const StTensor& t : f.tensors) {
    if (wanted.count(t.name)) continue;
    if (!c.has_training_state && t.name.rfind("optimizer.", 0) == 0)
      fail("tensor " + quoted(t.name) + ": optimizer state without metadata.training_state");
    fail("tensor " + quoted(t.name) + " is not part of the architecture");
  }
  std::map<std::string, const StTensor*> present;
  for (const StTensor& t : f.tensors) present[t.name] = &t;
  std::vector<const StTensor*> found;
  for (const Expected& e : want) {
    const StTensor* t = present.count(e.name) ? present[e.name] : nullptr;
    if (!t) fail("tensor " + quoted(e.name) + " is missing (shape " + shape_str(e.shape) + ")");
    if (t->dtype != StDtype::kF32) fail("tensor " + quoted(e.name) + ": dtype " + st_dtype_name(t->dtype) + ", expected F32");
    if (t->shape != e.shape) fail("tensor " + quoted(e.name) + ": shape " + shape_str(t->shape) + ", the architecture says " + shape_str(e.shape));
    found.push_back(t);
  }
  c.generator.resize(std::size_t(conditional_param_count(c.model.generator)));
  c.critic.resize(std::size_t(conditional_param_count(c.model.critic)));
  if (c.has_training_state) {
    c.generator_adam.m.resize(c.generator.size());
    c.generator_adam.v.resize(c.generator.size());
    c.critic_adam.m.resize(c.critic.size());
    c.critic_adam.v.resize(c.critic.size());
  }
  for (std::size_t k = 0; k < want.size(); ++k) {
    const Expected& e = want[k];
    const std::vector<float> v = found[k]->to_f32();
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i])) fail("tensor " + quoted(e.name) + ": element " + std::to_string(i) + " is not finite");
      if (e.non_negative && v[i] < 0.f) fail("tensor " + quoted(e.name) + ": element " + std::to_string(i) + " is negative (a second moment)");
      (*e.dest)[std::size_t(e.offset) + i] = v[i];
    }
  }
  return c;
}

std::string encode_checkpoint(const Checkpoint& c) { return encode_safetensors(checkpoint_to_safetensors(c)); }
Checkpoint decode_checkpoint(const std::string& bytes) { return checkpoint_from_safetensors(decode_safetensors(bytes)); }
void save_checkpoint(const std::string& path, const Checkpoint& c) { write_file_atomic(path, encode_checkpoint(c)); }

Checkpoint load_checkpoint(const std::string& path) {
  const std::string bytes = read_file(path);
  try {
    return decode_checkpoint(bytes);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
}

void check_checkpoint_matches(const Checkpoint& c, const std::string& task, const std::vector<VariableInfo>& vars) {
  if (c.task != task) fail("trained for task " + quoted(c.task) + ", not " + quoted(task));
  for (std::size_t i = 0; i < std::max(vars.size(), c.variables.size()); ++i) {
    if (i >= c.variables.size()) fail("the problem has variable " + quoted(vars[i].name) + ", the checkpoint does not");
    if (i >= vars.size()) fail("the checkpoint has variable " + quoted(c.variables[i].name) + ", the problem does not");
    const VariableInfo &a = c.variables[i], &b = vars[i];
    if (a.name != b.name || a.kind != b.kind || a.offset != b.offset || a.size != b.size)
      fail("variable " + std::to_string(i) + ": the checkpoint has " + quoted(a.name) + " (" + a.kind + ", offset " +
           std::to_string(a.offset) + ", size " + std::to_string(a.size) + "), the problem " + quoted(b.name) + " (" + b.kind +
           ", offset " + std::to_string(b.offset) + ", size " + std::to_string(b.size) + ")");
  }
}

}  // namespace dgcs::nn
