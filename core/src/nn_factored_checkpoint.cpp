#include "dgcs/nn/factored_checkpoint.h"

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/problem/sampling_order.h"
#include "nn_json_error.h"
#include "nn_trained_steps.h"

namespace dgcs::nn {

namespace {

using json = nlohmann::json;

[[noreturn]] void fail(const std::string& what) { throw Error("factored checkpoint: " + what); }
std::string q_(const std::string& s) { return json(s).dump(-1, ' ', false, json::error_handler_t::replace); }

std::string graph_json(const FactoredModel& m) {
  json g = json::array();
  for (const FactorNet& f : m.factors) g.push_back(json{{"variable", f.variable}, {"parents", f.parents}});
  return g.dump();
}
std::string channels_json(const FactoredModel& m) {
  json c = json::object();
  for (const FactorNet& f : m.factors) c[f.variable] = f.channels;
  return c.dump();
}
std::string betas_json(const FactoredModel& m) {
  json c = json::object();
  for (const FactorNet& f : m.factors) c[f.variable] = f.beta;
  return c.dump();
}

const std::string& meta(const SafetensorsFile& f, const std::string& key) {
  auto it = f.metadata.find(key);
  if (it == f.metadata.end()) fail("metadata." + key + " is missing");
  return it->second;
}

// metadata `key` must be the same JSON as `expected` (what the architecture says).
void agree(const SafetensorsFile& f, const std::string& key, const std::string& expected) {
  json a, b = json::parse(expected);
  try {
    a = json::parse(meta(f, key));
  } catch (const json::exception& e) {
    fail("metadata." + key + ": " + json_error(e));
  }
  if (a != b) fail("metadata." + key + " is " + a.dump() + ", the architecture says " + b.dump());
}

std::string prefix(const FactorNet& f) { return "factor." + f.variable + "."; }

}  // namespace

SafetensorsFile factored_checkpoint_to_safetensors(const FactoredCheckpoint& c) {
  validate_factored_model(c.model);
  check_layout(c.variables, c.model.x_dim, "variables");
  validate_train_config(c.config);
  const std::size_t nf = c.model.factors.size();
  if (c.generator.size() != nf || c.critic.size() != nf) fail("one generator and one critic buffer per factor needed");
  if (c.has_training_state && (c.generator_adam.size() != nf || c.critic_adam.size() != nf)) fail("one Adam state per network needed");
  SafetensorsFile f;
  json gsteps = json::array(), dsteps = json::array();
  for (std::size_t k = 0; k < nf; ++k) {
    const FactorNet& fn = c.model.factors[k];
    const std::vector<ParamInfo> gp = conditional_params(fn.generator), dp = conditional_params(fn.critic);
    if (std::int64_t(c.generator[k].size()) != conditional_param_count(fn.generator) ||
        std::int64_t(c.critic[k].size()) != conditional_param_count(fn.critic))
      fail("factor " + fn.variable + ": parameter buffers do not fit its architecture");
    auto add = [&](const std::string& pre, const std::vector<ParamInfo>& ps, const std::vector<float>& buf) {
      if (buf.size() != std::size_t(ps.empty() ? 0 : ps.back().offset + numel(ps.back().shape))) fail("factor " + fn.variable + ": a buffer of the wrong size");
      for (const ParamInfo& p : ps) f.tensors.push_back(StTensor::from_f32(pre + p.name, p.shape, buf.data() + p.offset));
    };
    add(prefix(fn) + "generator.", gp, c.generator[k]);
    add(prefix(fn) + "critic.", dp, c.critic[k]);
    if (c.has_training_state) {
      add("optimizer." + prefix(fn) + "generator.m.", gp, c.generator_adam[k].m);
      add("optimizer." + prefix(fn) + "generator.v.", gp, c.generator_adam[k].v);
      add("optimizer." + prefix(fn) + "critic.m.", dp, c.critic_adam[k].m);
      add("optimizer." + prefix(fn) + "critic.v.", dp, c.critic_adam[k].v);
      gsteps.push_back(c.generator_adam[k].step);
      dsteps.push_back(c.critic_adam[k].step);
    }
  }
  if (c.has_training_state)
    f.metadata["training_state"] =
        json{{"iteration", c.iteration}, {"generator_adam_steps", gsteps}, {"critic_adam_steps", dsteps}}.dump();
  f.metadata["trained_steps"] = std::to_string(c.iteration);  // kept by a stripped model too
  f.metadata["format"] = kFactoredCheckpointFormat;
  f.metadata["format_version"] = std::to_string(kFactoredCheckpointFormatVersion);
  f.metadata["model"] = "factored";
  f.metadata["architecture"] = factored_model_to_json(c.model);
  f.metadata["graph"] = graph_json(c.model);
  f.metadata["channels"] = channels_json(c.model);
  f.metadata["betas"] = betas_json(c.model);
  f.metadata["variable_layout"] = layout_to_json(c.variables);
  f.metadata["task"] = c.task;
  f.metadata["training_config"] = train_config_to_json(c.config);
  return f;
}

FactoredCheckpoint factored_checkpoint_from_safetensors(const SafetensorsFile& f) {
  const std::string& format = meta(f, "format");
  if (format != kFactoredCheckpointFormat)
    fail("metadata.format is " + q_(format) + ", expected \"" + kFactoredCheckpointFormat + "\"");
  const std::string& version = meta(f, "format_version");
  // version 1: no trained_steps (a stripped model's step count is lost); 2: with it
  if (version != "1" && version != std::to_string(kFactoredCheckpointFormatVersion))
    fail("metadata.format_version is " + q_(version) + "; this build reads versions 1 and " +
         std::to_string(kFactoredCheckpointFormatVersion));
  static const std::set<std::string> known = {"format", "format_version", "model", "architecture", "graph", "channels", "betas",
                                              "variable_layout", "task", "training_config", "training_state",
                                              "trained_steps"};
  for (const auto& kv : f.metadata)
    if (!known.count(kv.first)) fail("metadata." + kv.first + ": unknown field");
  if (meta(f, "model") != "factored") fail("metadata.model is " + q_(meta(f, "model")) + ", expected \"factored\"");
  FactoredCheckpoint c;
  try {
    c.model = factored_model_from_json(meta(f, "architecture"));
  } catch (const Error& e) {
    fail(std::string("metadata.") + e.what());
  }
  agree(f, "graph", graph_json(c.model));
  agree(f, "channels", channels_json(c.model));
  agree(f, "betas", betas_json(c.model));
  c.task = meta(f, "task");
  if (c.task.empty()) fail("metadata.task is empty");
  try {
    c.variables = layout_from_json(meta(f, "variable_layout"));
    check_layout(c.variables, c.model.x_dim, "metadata.variable_layout");
    c.config = train_config_from_json(meta(f, "training_config"));
  } catch (const Error& e) {
    fail(std::string("metadata.") + e.what());
  }
  for (const FactorNet& fn : c.model.factors) {  // every factor is the variable of that name in the layout
    bool ok = false;
    for (const VariableInfo& v : c.variables) ok = ok || (v.name == fn.variable && v.offset == fn.offset && v.size == fn.size);
    if (!ok) fail("factor " + q_(fn.variable) + " is not a variable of metadata.variable_layout at its offset and size");
  }
  const std::size_t nf = c.model.factors.size();
  auto st = f.metadata.find("training_state");
  c.has_training_state = st != f.metadata.end();
  c.generator.resize(nf), c.critic.resize(nf);
  if (c.has_training_state) {
    json j;
    try {
      j = json::parse(st->second);
    } catch (const json::exception& e) {
      fail("metadata.training_state: " + json_error(e));
    }
    if (!j.is_object() || j.size() != 3 || !j.contains("iteration") || !j["iteration"].is_number_unsigned())
      fail("metadata.training_state: expected {iteration, generator_adam_steps, critic_adam_steps}");
    c.iteration = std::int64_t(j["iteration"].get<std::uint64_t>());
    c.generator_adam.resize(nf), c.critic_adam.resize(nf);
    for (const char* k : {"generator_adam_steps", "critic_adam_steps"}) {
      if (!j.contains(k) || !j[k].is_array() || j[k].size() != nf)
        fail(std::string("metadata.training_state.") + k + ": expected one step count per factor (" + std::to_string(nf) + ")");
      for (std::size_t i = 0; i < nf; ++i) {
        if (!j[k][i].is_number_unsigned()) fail(std::string("metadata.training_state.") + k + ": not a non-negative integer");
        (std::string(k) == "generator_adam_steps" ? c.generator_adam : c.critic_adam)[i].step = std::int64_t(j[k][i].get<std::uint64_t>());
      }
    }
  }
  if (const std::string e = read_trained_steps(f.metadata, c.has_training_state, &c.iteration); !e.empty()) fail(e);
  struct Want {
    std::string name;
    Shape shape;
    std::vector<float>* dest;
    std::int64_t offset;
    bool nonneg;
  };
  std::vector<Want> want;
  for (std::size_t k = 0; k < nf; ++k) {
    const FactorNet& fn = c.model.factors[k];
    const std::vector<ParamInfo> gp = conditional_params(fn.generator), dp = conditional_params(fn.critic);
    auto expect = [&](const std::string& pre, const std::vector<ParamInfo>& ps, std::vector<float>* dest, std::int64_t n, bool nonneg) {
      dest->assign(std::size_t(n), 0.f);
      for (const ParamInfo& p : ps) want.push_back({pre + p.name, p.shape, dest, p.offset, nonneg});
    };
    const std::int64_t ng = conditional_param_count(fn.generator), nd = conditional_param_count(fn.critic);
    expect(prefix(fn) + "generator.", gp, &c.generator[k], ng, false);
    expect(prefix(fn) + "critic.", dp, &c.critic[k], nd, false);
    if (c.has_training_state) {
      expect("optimizer." + prefix(fn) + "generator.m.", gp, &c.generator_adam[k].m, ng, false);
      expect("optimizer." + prefix(fn) + "generator.v.", gp, &c.generator_adam[k].v, ng, true);
      expect("optimizer." + prefix(fn) + "critic.m.", dp, &c.critic_adam[k].m, nd, false);
      expect("optimizer." + prefix(fn) + "critic.v.", dp, &c.critic_adam[k].v, nd, true);
    }
  }
  std::map<std::string, const StTensor*> present;
  for (const StTensor& t : f.tensors) present[t.name] = &t;
  std::set<std::string> wanted;
  for (const Want& w : want) wanted.insert(w.name);
  for (const StTensor& t : f.tensors)
    if (!wanted.count(t.name)) fail("tensor " + q_(t.name) + " is not part of the architecture" +
                                    (t.name.rfind("optimizer.", 0) == 0 && !c.has_training_state ? " (optimizer state without metadata.training_state)" : ""));
  for (const Want& w : want) {
    auto it = present.find(w.name);
    if (it == present.end()) fail("tensor " + q_(w.name) + " is missing (shape " + shape_str(w.shape) + ")");
    const StTensor& t = *it->second;
    if (t.dtype != StDtype::kF32) fail("tensor " + q_(w.name) + ": dtype " + st_dtype_name(t.dtype) + ", expected F32");
    if (t.shape != w.shape) fail("tensor " + q_(w.name) + ": shape " + shape_str(t.shape) + ", the architecture says " + shape_str(w.shape));
    const std::vector<float> v = t.to_f32();
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i])) fail("tensor " + q_(w.name) + ": element " + std::to_string(i) + " is not finite");
      if (w.nonneg && v[i] < 0.f) fail("tensor " + q_(w.name) + ": element " + std::to_string(i) + " is negative (a second moment)");
      (*w.dest)[std::size_t(w.offset) + i] = v[i];
    }
  }
  return c;
}

void save_factored_checkpoint(const std::string& path, const FactoredCheckpoint& c) {
  write_file_atomic(path, encode_safetensors(factored_checkpoint_to_safetensors(c)));
}

FactoredCheckpoint load_factored_checkpoint(const std::string& path) {
  const std::string bytes = read_file(path);
  try {
    return factored_checkpoint_from_safetensors(decode_safetensors(bytes));
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
}

std::string checkpoint_model_kind(const std::string& path) {
  SafetensorsFile f;
  try {
    f = decode_safetensors(read_file(path));
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  auto it = f.metadata.find("format");
  if (it == f.metadata.end()) throw Error(path + ": a safetensors file without metadata.format: not a dgcs checkpoint");
  if (it->second == kCheckpointFormat) return "joint";
  if (it->second == kFactoredCheckpointFormat) return "factored";
  throw Error(path + ": metadata.format is " + q_(it->second) + ", not a dgcs checkpoint (\"" + kCheckpointFormat + "\" or \"" +
              kFactoredCheckpointFormat + "\")");
}

void check_factored_checkpoint_matches(const FactoredCheckpoint& c, const std::string& task, const std::vector<VariableInfo>& vars,
                                       const std::vector<Factor>& order) {
  Checkpoint shell;  // the joint checkpoint's task and layout check
  shell.task = c.task;
  shell.variables = c.variables;
  check_checkpoint_matches(shell, task, vars);
  if (order.size() != c.model.factors.size())
    fail("the checkpoint has " + std::to_string(c.model.factors.size()) + " factors, the problem's graph " + std::to_string(order.size()));
  for (std::size_t k = 0; k < order.size(); ++k) {
    const FactorNet& f = c.model.factors[k];
    if (f.variable != order[k].variable || f.parents != order[k].parents)
      fail("factor " + std::to_string(k) + " (" + f.variable + ") does not match the sampling order: the checkpoint's is " +
           sampling_order_text(checkpoint_sampling_order(c)) + ", this run's " + sampling_order_text(order));
  }
}

std::vector<Factor> checkpoint_sampling_order(const FactoredCheckpoint& c) {
  std::vector<Factor> order;
  for (const FactorNet& f : c.model.factors) order.push_back({f.variable, f.parents});
  return order;
}

void check_factored_checkpoint_fits(const FactoredCheckpoint& c, const Problem& problem) {
  const std::vector<Factor> order = checkpoint_sampling_order(c);
  check_factored_checkpoint_matches(c, problem.task(), problem.variables(), order);
  check_sampling_order(problem, order);
}

}  // namespace dgcs::nn
