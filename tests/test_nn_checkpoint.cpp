// safetensors files and checkpoints: round trips (bit-exact), the layout of what is written,
// a refusal table for damaged or mismatched files (each refusal's message names the tensor or
// field), the model and training-config JSON, and a pure numpy reader of the format (where a
// python3 with numpy is found; skipped otherwise).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/math/philox.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/model.h"
#include "dgcs/nn/safetensors.h"

namespace {

namespace fs = std::filesystem;
using namespace dgcs::nn;
using json = nlohmann::json;
using dgcs::VariableInfo;

fs::path temp_dir(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("dgcs_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string le64(std::uint64_t n) {
  std::string s;
  for (int i = 0; i < 8; ++i) s += char((n >> (8 * i)) & 0xff);
  return s;
}

// A file from a header text and a data buffer.
std::string raw_file(const std::string& header, const std::string& buffer) { return le64(header.size()) + header + buffer; }

// The message of the dgcs::Error that f throws ("" when it does not throw).
std::string refusal(const std::function<void()>& f) {
  try {
    f();
  } catch (const dgcs::Error& e) {
    return e.what();
  }
  return "";
}

SafetensorsFile sample_file() {
  SafetensorsFile f;
  const std::vector<float> a = {1.f, -2.5f, 3.25f, 1e-30f, -0.f, 7.f};
  const std::vector<double> b = {1.0 / 3, -1e300};
  f.tensors.push_back(StTensor::from_f32("layer.0.weight", {2, 3}, a.data()));
  f.tensors.push_back(StTensor::from_f64("b", {2}, b.data()));
  StTensor u;
  u.name = "mask";
  u.dtype = StDtype::kU8;
  u.shape = {3};
  u.bytes = std::string("\x00\xff\x07", 3);
  f.tensors.push_back(u);
  f.tensors.push_back(StTensor::from_f32("empty", {0, 4}, nullptr));
  const float s = 42.f;
  f.tensors.push_back(StTensor::from_f32("scalar", {}, &s));
  f.metadata["format"] = "test";
  f.metadata["note"] = "UTF-8: \xc3\xa9";
  return f;
}

TEST(NnSafetensors, RoundTripIsExactAndTheLayoutIsTheFormat) {
  const SafetensorsFile f = sample_file();
  const std::string bytes = encode_safetensors(f);
  std::uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= std::uint64_t(std::uint8_t(bytes[i])) << (8 * i);
  EXPECT_EQ((8 + n) % 8, 0u) << "the data buffer starts 8-byte aligned";
  EXPECT_EQ(bytes[8], '{');
  const json h = json::parse(bytes.substr(8, n));
  EXPECT_EQ(h["layer.0.weight"]["dtype"], "F32");
  EXPECT_EQ(h["layer.0.weight"]["shape"], json::array({2, 3}));
  EXPECT_EQ(h["layer.0.weight"]["data_offsets"], json::array({0, 24}));
  EXPECT_EQ(h["b"]["data_offsets"], json::array({24, 40}));
  EXPECT_EQ(h["mask"]["data_offsets"], json::array({40, 43}));
  EXPECT_EQ(h["empty"]["data_offsets"], json::array({43, 43}));
  EXPECT_EQ(h["scalar"]["shape"], json::array());
  EXPECT_EQ(h["__metadata__"]["format"], "test");
  EXPECT_EQ(bytes.size(), 8 + n + 47);
  float first;
  std::memcpy(&first, bytes.data() + 8 + n, 4);
  EXPECT_EQ(first, 1.f) << "little-endian raw data";

  const SafetensorsFile g = decode_safetensors(bytes);
  ASSERT_EQ(g.tensors.size(), f.tensors.size());
  for (std::size_t i = 0; i < f.tensors.size(); ++i) {
    EXPECT_EQ(g.tensors[i].name, f.tensors[i].name) << "file order is offset order";
    EXPECT_EQ(g.tensors[i].dtype, f.tensors[i].dtype);
    EXPECT_EQ(g.tensors[i].shape, f.tensors[i].shape);
    EXPECT_EQ(g.tensors[i].bytes, f.tensors[i].bytes);
  }
  EXPECT_EQ(g.metadata, f.metadata);
  EXPECT_EQ(g.find("b")->to_f64()[1], -1e300);
  EXPECT_EQ(encode_safetensors(g), bytes) << "decode then encode gives the same bytes";
  EXPECT_NE(refusal([&] { g.find("b")->to_f32(); }).find("dtype F64, expected F32"), std::string::npos);
}

TEST(NnSafetensors, EncodeRefusesBadTensors) {
  const float v[2] = {1, 2};
  SafetensorsFile f;
  f.tensors.push_back(StTensor::from_f32("a", {2}, v));
  f.tensors.push_back(StTensor::from_f32("a", {2}, v));
  EXPECT_NE(refusal([&] { encode_safetensors(f); }).find("two tensors are named \"a\""), std::string::npos);
  f.tensors[1].name = "";
  EXPECT_NE(refusal([&] { encode_safetensors(f); }).find("empty name"), std::string::npos);
  f.tensors[1].name = "__metadata__";
  EXPECT_NE(refusal([&] { encode_safetensors(f); }).find("__metadata__"), std::string::npos);
  f.tensors[1].name = "b";
  f.tensors[1].shape = {3};
  EXPECT_NE(refusal([&] { encode_safetensors(f); }).find("tensor \"b\": 8 bytes, but shape [3] of F32 needs 12"), std::string::npos);
}

TEST(NnSafetensors, RefusalTable) {
  const std::string t8(8, '\0');  // a buffer of 8 bytes
  const std::string good = encode_safetensors(sample_file());
  struct Case {
    const char* what;
    std::string bytes;
    const char* message;  // a part of the expected message
  };
  const std::vector<Case> cases = {
      {"shorter than the length field", std::string("\x10\x00\x00", 3), "fewer than the 8 of the header length"},
      {"header length past the end", le64(1000) + "{}", "header length 1000 runs past the end of the file"},
      {"header length over the limit", le64(std::uint64_t(1) << 40) + "{}", "exceeds the limit"},
      {"not a JSON object", raw_file("[1, 2]", ""), "does not start with '{'"},
      {"JSON syntax error", raw_file("{\"a\": {\"dtype\": \"F32\",}", ""), "JSON syntax error at byte"},
      {"invalid UTF-8", raw_file("{\"\xff\": 1}", ""), "JSON syntax error"},
      {"duplicate tensor", raw_file(R"({"a": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]}, "a": {"dtype": "F32", "shape": [1], "data_offsets": [4, 8]}})", t8), "duplicate key \"a\""},
      {"duplicate field", raw_file(R"({"a": {"dtype": "F32", "dtype": "F64", "shape": [2], "data_offsets": [0, 8]}})", t8), "duplicate key \"dtype\""},
      {"nested too deep", raw_file(R"({"a": {"dtype": "F32", "shape": [[1]], "data_offsets": [0, 4]}})", "1234"), "nested deeper"},
      {"metadata value not a string", raw_file(R"({"__metadata__": {"k": 1}})", ""), "__metadata__.\"k\": value is not a string"},
      {"metadata not an object", raw_file(R"({"__metadata__": "x"})", ""), "__metadata__: not an object"},
      {"tensor entry not an object", raw_file(R"({"a": 1})", ""), "tensor \"a\": not an object"},
      {"unknown field", raw_file(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8], "x": 0}})", t8), "tensor \"a\": unknown field \"x\""},
      {"missing field", raw_file(R"({"a": {"dtype": "F32", "shape": [2]}})", t8), "tensor \"a\": field \"data_offsets\" is missing"},
      {"unknown dtype", raw_file(R"({"a": {"dtype": "F33", "shape": [2], "data_offsets": [0, 8]}})", t8), "tensor \"a\": unknown dtype \"F33\""},
      {"negative dimension", raw_file(R"({"a": {"dtype": "F32", "shape": [-2], "data_offsets": [0, 8]}})", t8), "tensor \"a\": shape holds"},
      {"fractional dimension", raw_file(R"({"a": {"dtype": "F32", "shape": [2.0], "data_offsets": [0, 8]}})", t8), "tensor \"a\": shape holds"},
      {"rank over the limit", raw_file(R"({"a": {"dtype": "U8", "shape": [1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1], "data_offsets": [0, 1]}})", "x"), "rank 17 exceeds"},
      {"shape overflows", raw_file(R"({"a": {"dtype": "F32", "shape": [4611686018427387904, 4], "data_offsets": [0, 8]}})", t8), "tensor \"a\": shape [4611686018427387904, 4] is too large"},
      {"offsets not a pair", raw_file(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0]}})", t8), "tensor \"a\": data_offsets is not a pair"},
      {"offsets reversed", raw_file(R"({"a": {"dtype": "F32", "shape": [0], "data_offsets": [8, 0]}})", t8), "end before they begin"},
      {"offsets past the buffer", raw_file(R"({"a": {"dtype": "F32", "shape": [4], "data_offsets": [0, 16]}})", t8), "tensor \"a\": data_offsets [0, 16] run past the data buffer (8 bytes"},
      {"size does not match the shape", raw_file(R"({"a": {"dtype": "F32", "shape": [3], "data_offsets": [0, 8]}})", t8), "tensor \"a\": data_offsets [0, 8] hold 8 bytes, but shape [3] of F32 needs 12"},
      {"overlap", raw_file(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}, "b": {"dtype": "F32", "shape": [1], "data_offsets": [4, 8]}})", t8), "tensor \"b\" (bytes [4, 8)) overlaps tensor \"a\""},
      {"hole", raw_file(R"({"a": {"dtype": "F32", "shape": [1], "data_offsets": [4, 8]}})", t8), "bytes [0, 4) of the data buffer belong to no tensor (before tensor \"a\")"},
      {"bytes after the last tensor", raw_file(R"({"a": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]}})", t8), "4 bytes after the last tensor"},
      {"empty name", raw_file(R"({"": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]}})", "1234"), "empty name"},
      {"truncated file", good.substr(0, good.size() - 5), "run past the data buffer"},
      {"truncated header", good.substr(0, 40), "runs past the end of the file"},
  };
  for (const Case& c : cases) {
    const std::string m = refusal([&] { decode_safetensors(c.bytes); });
    EXPECT_NE(m.find(c.message), std::string::npos) << c.what << ": got \"" << m << "\"";
    EXPECT_EQ(m.rfind("safetensors: ", 0), 0u) << c.what << ": " << m;
  }
  // Trailing spaces after the header's JSON are padding, allowed.
  EXPECT_NO_THROW(decode_safetensors(raw_file(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}}      )", t8)));
}

// ---- checkpoints ----

GanModel small_model() {
  GanModelConfig c;
  c.x_dim = 9;
  c.z_dim = 3;
  c.tau_shape = {2, 8, 12};
  c.encoder_channels = {3, 4};
  c.feature_dim = 5;
  c.generator_hidden = {6, 7};
  c.critic_hidden = {8};
  c.generator_layer_norm = true;
  std::vector<VariableInfo> vars(3);
  vars[0] = {"p", "pose_wxyz", "a pose", 0, 7};
  vars[1] = {"q", "joints", "two joints", 7, 2};
  c.head = head_for_variables({vars[0], vars[1]}, std::vector<double>(9, -1.0), std::vector<double>(9, 2.0));
  return make_gan_model(c);
}

std::vector<VariableInfo> small_vars() {
  std::vector<VariableInfo> v(2);
  v[0] = {"p", "pose_wxyz", "a pose", 0, 7};
  v[1] = {"q", "joints", "two joints", 7, 2};
  return v;
}

Checkpoint small_checkpoint(bool with_state) {
  Checkpoint c;
  c.model = small_model();
  c.task = "toy";
  c.variables = small_vars();
  c.config.seed = 18446744073709551615ull;  // 2^64 - 1: kept exactly (as a string)
  c.config.beta = 0.5;
  c.generator.resize(std::size_t(conditional_param_count(c.model.generator)));
  c.critic.resize(std::size_t(conditional_param_count(c.model.critic)));
  init_params(c.model.generator, 3, 0, c.generator.data());
  init_params(c.model.critic, 3, 100, c.critic.data());
  if (with_state) {
    c.has_training_state = true;
    c.iteration = 123;
    c.generator_adam.reset(std::int64_t(c.generator.size()));
    c.critic_adam.reset(std::int64_t(c.critic.size()));
    c.generator_adam.step = 123;
    c.critic_adam.step = 615;
    dgcs::PhiloxStream r(1, 2);
    for (float& v : c.generator_adam.m) v = float(r.uniform(-1, 1));
    for (float& v : c.generator_adam.v) v = float(r.uniform(0, 1));
    for (float& v : c.critic_adam.m) v = float(r.uniform(-1, 1));
    for (float& v : c.critic_adam.v) v = float(r.uniform(0, 1));
  }
  return c;
}

void expect_same(const Checkpoint& a, const Checkpoint& b) {
  EXPECT_EQ(model_to_json(a.model), model_to_json(b.model));
  EXPECT_EQ(a.task, b.task);
  ASSERT_EQ(a.variables.size(), b.variables.size());
  for (std::size_t i = 0; i < a.variables.size(); ++i) {
    EXPECT_EQ(a.variables[i].name, b.variables[i].name);
    EXPECT_EQ(a.variables[i].kind, b.variables[i].kind);
    EXPECT_EQ(a.variables[i].meaning, b.variables[i].meaning);
    EXPECT_EQ(a.variables[i].offset, b.variables[i].offset);
    EXPECT_EQ(a.variables[i].size, b.variables[i].size);
  }
  EXPECT_EQ(train_config_to_json(a.config), train_config_to_json(b.config));
  EXPECT_EQ(a.config.seed, b.config.seed);
  EXPECT_EQ(a.generator, b.generator);
  EXPECT_EQ(a.critic, b.critic);
  EXPECT_EQ(a.has_training_state, b.has_training_state);
  EXPECT_EQ(a.iteration, b.iteration);
  EXPECT_EQ(a.generator_adam.step, b.generator_adam.step);
  EXPECT_EQ(a.critic_adam.step, b.critic_adam.step);
  EXPECT_EQ(a.generator_adam.m, b.generator_adam.m);
  EXPECT_EQ(a.generator_adam.v, b.generator_adam.v);
  EXPECT_EQ(a.critic_adam.m, b.critic_adam.m);
  EXPECT_EQ(a.critic_adam.v, b.critic_adam.v);
}

TEST(NnCheckpoint, RoundTripThroughAFileIsExact) {
  const fs::path dir = temp_dir("nn_ckpt");
  for (bool state : {false, true}) {
    const Checkpoint c = small_checkpoint(state);
    const std::string path = (dir / "m.safetensors").string();
    save_checkpoint(path, c);
    const Checkpoint d = load_checkpoint(path);
    expect_same(c, d);
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
    EXPECT_EQ(files, 1u) << "no temporary file left beside the checkpoint";
    // The names and shapes of model.h's layout, with the network prefixes.
    const SafetensorsFile f = load_safetensors(path);
    ASSERT_NE(f.find("generator.encoder.0.weight"), nullptr);
    EXPECT_EQ(f.find("generator.encoder.0.weight")->shape, (Shape{3, 2, 4, 4}));
    EXPECT_EQ(f.find("critic.mlp.2.bias")->shape, (Shape{1}));
    EXPECT_EQ(f.find("optimizer.critic.v.mlp.0.weight") != nullptr, state);
    EXPECT_EQ(f.metadata.at("format"), "dgcs-checkpoint");
    EXPECT_EQ(f.metadata.at("format_version"), "1");
    EXPECT_EQ(f.metadata.count("training_state"), state ? 1u : 0u);
    EXPECT_EQ(f.metadata.at("trained_steps"), state ? "123" : "0");
  }
  // a model without optimizer state (dgcs model strip) keeps its step count; a file without
  // trained_steps (written before it) reads as step 0
  Checkpoint stripped = small_checkpoint(true);
  stripped.has_training_state = false;
  stripped.generator_adam = {};
  stripped.critic_adam = {};
  SafetensorsFile sf = checkpoint_to_safetensors(stripped);
  EXPECT_EQ(checkpoint_from_safetensors(sf).iteration, 123);
  sf.metadata.erase("trained_steps");
  EXPECT_EQ(checkpoint_from_safetensors(sf).iteration, 0);
  fs::remove_all(dir);
}

TEST(NnCheckpoint, RefusalTable) {
  const SafetensorsFile good = checkpoint_to_safetensors(small_checkpoint(true));
  ASSERT_NO_THROW(checkpoint_from_safetensors(good));
  auto set_meta = [](const std::string& k, const std::string& v) { return [=](SafetensorsFile& f) { f.metadata[k] = v; }; };
  auto edit_arch = [](const std::function<void(json&)>& e) {
    return [=](SafetensorsFile& f) {
      json a = json::parse(f.metadata["architecture"]);
      e(a);
      f.metadata["architecture"] = a.dump();
    };
  };
  auto tensor = [](SafetensorsFile& f, const std::string& name) -> StTensor& {
    for (StTensor& t : f.tensors)
      if (t.name == name) return t;
    throw std::runtime_error("no tensor " + name);
  };
  struct Case {
    const char* what;
    std::function<void(SafetensorsFile&)> edit;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"another format", set_meta("format", "gguf"), "metadata.format is \"gguf\", expected \"dgcs-checkpoint\""},
      {"a newer version", set_meta("format_version", "2"), "metadata.format_version is \"2\"; this build reads version 1"},
      {"no architecture", [](SafetensorsFile& f) { f.metadata.erase("architecture"); }, "metadata.architecture is missing"},
      {"architecture not JSON", set_meta("architecture", "{"), "metadata.architecture: JSON syntax error"},
      {"unknown layer kind", edit_arch([](json& a) { a["generator"]["mlp"]["layers"][1]["kind"] = "swish"; }),
       "metadata.architecture.generator.mlp.layers[1].kind: unknown layer kind \"swish\""},
      {"a smooth critic", edit_arch([](json& a) { a["critic"]["mlp"]["layers"][1] = json{{"kind", "tanh"}}; }),
       "critic.mlp.layers[1] (tanh): the critic's MLP must be piecewise linear"},
      {"inconsistent sizes", edit_arch([](json& a) { a["generator"]["mlp"]["layers"][0]["in"] = 99; }),
       "metadata.architecture.generator.mlp: layers[0] (linear): in = 99 but the input has 8 features"},
      {"unknown architecture field", edit_arch([](json& a) { a["critic"]["dropout"] = 0.5; }), "architecture.critic.dropout: unknown field"},
      {"layout does not tile x", set_meta("variable_layout", R"([{"name": "p", "kind": "pose_wxyz", "meaning": "", "offset": 0, "size": 7}])"),
       "metadata.variable_layout: the variables cover 7 of the 9 values of x"},
      {"layout field", set_meta("variable_layout", R"([{"name": "p", "kind": "pose_wxyz", "offset": 0, "size": 9}])"),
       "metadata.variable_layout[0].meaning: missing"},
      {"bad training config", set_meta("training_config", R"({"batch": 0})"), "metadata.training_config"},
      {"bad training state", set_meta("training_state", R"({"iteration": -1, "generator_adam_step": 0, "critic_adam_step": 0})"),
       "metadata.training_state.iteration"},
      {"unknown metadata", set_meta("comment", "x"), "metadata.comment: unknown field"},
      {"trained steps not a number", set_meta("trained_steps", "-4"), "metadata.trained_steps is \"-4\", expected a non-negative integer"},
      {"trained steps against the training state", set_meta("trained_steps", "122"),
       "metadata.trained_steps is 122 but metadata.training_state.iteration is 123"},
      {"missing tensor",
       [](SafetensorsFile& f) {
         f.tensors.erase(std::remove_if(f.tensors.begin(), f.tensors.end(), [](const StTensor& t) { return t.name == "critic.mlp.0.bias"; }),
                         f.tensors.end());
       },
       "tensor \"critic.mlp.0.bias\" is missing (shape [8])"},
      {"extra tensor", [](SafetensorsFile& f) { f.tensors.push_back(f.tensors[0]); f.tensors.back().name = "generator.mlp.99.weight"; },
       "tensor \"generator.mlp.99.weight\" is not part of the architecture"},
      {"optimizer state without a training state", [](SafetensorsFile& f) { f.metadata.erase("training_state"); },
       "optimizer state without metadata.training_state"},
      {"wrong dtype",
       [&](SafetensorsFile& f) {
         StTensor& t = tensor(f, "generator.mlp.0.bias");
         const std::vector<float> v = t.to_f32();
         const std::vector<double> d(v.begin(), v.end());
         t = StTensor::from_f64(t.name, t.shape, d.data());
       },
       "tensor \"generator.mlp.0.bias\": dtype F64, expected F32"},
      {"wrong shape", [&](SafetensorsFile& f) { tensor(f, "critic.mlp.0.weight").shape = {13, 8}; },
       "tensor \"critic.mlp.0.weight\": shape [13, 8], the architecture says [8, 14]"},
      {"not finite",
       [&](SafetensorsFile& f) {
         const float nan = std::numeric_limits<float>::quiet_NaN();
         std::memcpy(&tensor(f, "generator.encoder.0.weight").bytes[8], &nan, 4);
       },
       "tensor \"generator.encoder.0.weight\": element 2 is not finite"},
      {"negative second moment",
       [&](SafetensorsFile& f) {
         const float neg = -1.f;
         std::memcpy(&tensor(f, "optimizer.generator.v.mlp.0.weight").bytes[0], &neg, 4);
       },
       "tensor \"optimizer.generator.v.mlp.0.weight\": element 0 is negative"},
  };
  for (const Case& c : cases) {
    SafetensorsFile f = good;
    c.edit(f);
    const std::string m = refusal([&] { checkpoint_from_safetensors(f); });
    EXPECT_NE(m.find(c.message), std::string::npos) << c.what << ": got \"" << m << "\"";
    EXPECT_EQ(m.rfind("checkpoint: ", 0), 0u) << c.what << ": " << m;
  }
}

TEST(NnCheckpoint, DamagedFilesAreRefusedNamingThePath) {
  const fs::path dir = temp_dir("nn_ckpt_bad");
  const std::string path = (dir / "m.safetensors").string();
  const std::string bytes = encode_checkpoint(small_checkpoint(true));
  dgcs::write_file_atomic(path, bytes.substr(0, bytes.size() - 1));
  std::string m = refusal([&] { load_checkpoint(path); });
  EXPECT_EQ(m.rfind(path + ": safetensors: ", 0), 0u) << m;
  EXPECT_NE(m.find("run past the data buffer"), std::string::npos) << m;
  // One flipped byte inside the header's JSON.
  std::string flipped = bytes;
  flipped[20] = '\x01';
  dgcs::write_file_atomic(path, flipped);
  m = refusal([&] { load_checkpoint(path); });
  EXPECT_NE(m.find("JSON syntax error"), std::string::npos) << m;
  EXPECT_NE(refusal([&] { load_checkpoint((dir / "missing.safetensors").string()); }).find("missing.safetensors"), std::string::npos);
  fs::remove_all(dir);
}

TEST(NnCheckpoint, MismatchedProblemIsRefused) {
  const Checkpoint c = small_checkpoint(false);
  EXPECT_NO_THROW(check_checkpoint_matches(c, "toy", small_vars()));
  EXPECT_NE(refusal([&] { check_checkpoint_matches(c, "pick-place", small_vars()); }).find("trained for task \"toy\", not \"pick-place\""),
            std::string::npos);
  std::vector<VariableInfo> v = small_vars();
  v[1].name = "q1";
  EXPECT_NE(refusal([&] { check_checkpoint_matches(c, "toy", v); }).find("variable 1: the checkpoint has \"q\""), std::string::npos);
  v = small_vars();
  v.push_back({"r", "joints", "", 9, 1});
  EXPECT_NE(refusal([&] { check_checkpoint_matches(c, "toy", v); }).find("the problem has variable \"r\""), std::string::npos);
}

TEST(NnModel, JsonRoundTripAndFieldErrors) {
  const GanModel m = small_model();
  const std::string j = model_to_json(m);
  EXPECT_EQ(model_to_json(model_from_json(j)), j);
  json a = json::parse(j);
  a["generator"]["encoder"]["layers"][0]["stride"] = 0;
  EXPECT_NE(refusal([&] { model_from_json(a.dump()); }).find("architecture.generator.encoder.layers[0].stride: must be an integer in [1, 64]"),
            std::string::npos);
  a = json::parse(j);
  a["generator"]["mlp"]["layers"].back()["segments"][1]["offset"] = 4;
  EXPECT_NE(refusal([&] { model_from_json(a.dump()); }).find("segments[1] (unit): offset 4, expected 3"), std::string::npos);
  a = json::parse(j);
  a["x_dim"] = 10;
  EXPECT_NE(refusal([&] { model_from_json(a.dump()); }).find("architecture.generator.mlp: output [9], expected [10]"), std::string::npos);
  // The layout of the parameters: layer order, weight then bias, encoder before MLP.
  const std::vector<ParamInfo> p = conditional_params(m.generator);
  EXPECT_EQ(p[0].name, "encoder.0.weight");
  EXPECT_EQ(p[0].offset, 0);
  EXPECT_EQ(p[1].name, "encoder.0.bias");
  EXPECT_EQ(p[1].offset, 3 * 2 * 4 * 4);
  std::int64_t at = 0;
  for (const ParamInfo& q : p) {
    EXPECT_EQ(q.offset, at) << q.name;
    at += numel(q.shape);
  }
  EXPECT_EQ(at, conditional_param_count(m.generator));
}

TEST(NnModel, TrainConfigJsonRoundTrip) {
  GanTrainConfig c;
  c.seed = 18446744073709551615ull;
  c.beta = 0.125;
  c.critic_steps = 3;
  c.adam_critic.lr = 3e-4;
  const GanTrainConfig d = train_config_from_json(train_config_to_json(c));
  EXPECT_EQ(d.seed, c.seed);
  EXPECT_EQ(train_config_to_json(d), train_config_to_json(c));
  json j = json::parse(train_config_to_json(c));
  j["seed"] = "18446744073709551616";
  EXPECT_NE(refusal([&] { train_config_from_json(j.dump()); }).find("training_config.seed"), std::string::npos);
  j = json::parse(train_config_to_json(c));
  j["adam_critic"]["beta2"] = 1.0;
  EXPECT_NE(refusal([&] { train_config_from_json(j.dump()); }).find("training_config.adam_critic.beta2: must be in [0, 1)"), std::string::npos);
}

// A python3 that imports numpy, or "" when there is none.
std::string python_with_numpy() {
  for (const char* py : {"python3", "/usr/bin/python3"}) {
    const std::string cmd = std::string(py) + " -c 'import numpy' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return py;
  }
  return "";
}

TEST(NnCheckpoint, NumpyReadsTheFile) {
  const std::string py = python_with_numpy();
  if (py.empty()) GTEST_SKIP() << "no python3 with numpy here (Debian: python3-numpy)";
  const fs::path dir = temp_dir("nn_ckpt_numpy");
  const Checkpoint c = small_checkpoint(true);
  const std::string path = (dir / "m.safetensors").string();
  save_checkpoint(path, c);
  // A reader of the format with json and numpy only (the safetensors package is not needed).
  const std::string script = (dir / "read.py").string();
  dgcs::write_file_atomic(script, R"(import json, struct, sys
import numpy as np
raw = open(sys.argv[1], 'rb').read()
n, = struct.unpack('<Q', raw[:8])
header = json.loads(raw[8:8 + n])
buf = raw[8 + n:]
meta = header.pop('__metadata__')
assert meta['format'] == 'dgcs-checkpoint' and meta['format_version'] == '1', meta
arch = json.loads(meta['architecture'])
layout = json.loads(meta['variable_layout'])
assert [v['name'] for v in layout] == ['p', 'q'], layout
assert json.loads(meta['training_config'])['seed'] == '18446744073709551615'
dt = {'F32': '<f4', 'F64': '<f8'}
out = {}
for name, t in sorted(header.items()):
    b, e = t['data_offsets']
    a = np.frombuffer(buf[b:e], dtype=dt[t['dtype']]).reshape(t['shape'])
    out[name] = {'shape': list(a.shape), 'sum': float(a.astype(np.float64).sum()), 'first': float(a.ravel()[0])}
print(json.dumps({'x_dim': arch['x_dim'], 'tensors': out}))
)");
  const std::string cmd = py + " " + script + " " + path + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[4096];
  while (fgets(buf, sizeof buf, p)) out += buf;
  ASSERT_EQ(pclose(p), 0) << out;
  const json r = json::parse(out);
  EXPECT_EQ(r["x_dim"], 9);
  const SafetensorsFile f = checkpoint_to_safetensors(c);
  EXPECT_EQ(r["tensors"].size(), f.tensors.size());
  for (const StTensor& t : f.tensors) {
    ASSERT_TRUE(r["tensors"].contains(t.name)) << t.name;
    const json& e = r["tensors"][t.name];
    EXPECT_EQ(e["shape"].get<Shape>(), t.shape) << t.name;
    const std::vector<float> v = t.to_f32();
    double s = 0;
    for (float x : v) s += double(x);
    EXPECT_NEAR(e["sum"].get<double>(), s, 1e-9 * (1 + std::fabs(s))) << t.name;
    EXPECT_EQ(e["first"].get<double>(), double(v[0])) << t.name;
  }
  fs::remove_all(dir);
}

}  // namespace
