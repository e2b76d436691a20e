// A trained (or training) model as one safetensors file (dgcs/nn/safetensors.h; docs/nn.md):
//   tensors  "generator.<param>", "critic.<param>" (F32, the shapes of model.h's layout), and with
//            a training state "optimizer.generator.m.<param>", ".v.<param>", the same for the critic;
//   metadata "format" = "dgcs-checkpoint", "format_version" = "1", "architecture" (model JSON),
//            "variable_layout" (JSON list of {name, kind, meaning, offset, size}), "task",
//            "training_config" (JSON), "training_state" (JSON {iteration, generator_adam_step,
//            critic_adam_step}; absent for a model without optimizer state), "trained_steps" (the
//            generator updates done, kept by a model without optimizer state; optional on reading).
// Loading checks all of it: the format and version, the architecture, that the variable layout
// tiles x, that every tensor the architecture needs is there with dtype F32 and its shape and
// finite values, and that no other tensor is; a failure names the tensor or metadata field.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dgcs/nn/model.h"
#include "dgcs/nn/safetensors.h"
#include "dgcs/nn/train_config.h"
#include "dgcs/problem/problem.h"

namespace dgcs::nn {

constexpr const char* kCheckpointFormat = "dgcs-checkpoint";
constexpr int kCheckpointFormatVersion = 1;

struct Checkpoint {
  GanModel model;
  std::string task;                     // e.g. "pick-place", "toy-circles"
  std::vector<VariableInfo> variables;  // the layout of x; tiles [0, model.x_dim)
  GanTrainConfig config;
  std::vector<float> generator, critic;  // flat parameter buffers (model.h's layout)
  bool has_training_state = false;
  std::int64_t iteration = 0;            // generator updates done (also without training state)
  AdamState generator_adam, critic_adam;
};

SafetensorsFile checkpoint_to_safetensors(const Checkpoint& ckpt);
Checkpoint checkpoint_from_safetensors(const SafetensorsFile& file);

std::string encode_checkpoint(const Checkpoint& ckpt);
Checkpoint decode_checkpoint(const std::string& bytes);  // messages "checkpoint: ..." / "safetensors: ..."
void save_checkpoint(const std::string& path, const Checkpoint& ckpt);  // atomic
Checkpoint load_checkpoint(const std::string& path);                    // the path in messages

// The "variable_layout" metadata (JSON list of {name, kind, meaning, offset, size}) and back;
// check_layout throws "checkpoint: WHERE[i]...." unless the variables tile [0, x_dim) in order.
std::string layout_to_json(const std::vector<VariableInfo>& variables);
std::vector<VariableInfo> layout_from_json(const std::string& text);
void check_layout(const std::vector<VariableInfo>& variables, int x_dim, const std::string& where);

// Throws dgcs::Error when a checkpoint does not fit a problem: another task, or another variable
// layout (names, kinds, offsets, sizes; the first difference named).
void check_checkpoint_matches(const Checkpoint& ckpt, const std::string& task, const std::vector<VariableInfo>& variables);

}  // namespace dgcs::nn
