// A factored model (dgcs/nn/factored_trainer.h FactoredCheckpoint) as one safetensors file:
//   tensors  "factor.<v>.generator.<param>", "factor.<v>.critic.<param>" per variable v, and with
//            a training state "optimizer.factor.<v>.generator.m.<param>", ".v.<param>", the same
//            for the critic;
//   metadata "format" = "dgcs-factored-checkpoint", "format_version" = "2" ("1" still read), "model" = "factored",
//            "architecture" (factored_model_to_json), "graph" (JSON [{variable, parents}], the
//            sampling order), "channels" (JSON {v: [C_v]}), "betas" (JSON {v: beta_v}), "task",
//            "variable_layout", "training_config", "training_state" (JSON {iteration,
//            generator_adam_steps: [..], critic_adam_steps: [..]}; absent without optimizer state),
//            "trained_steps" (the step count, also in a model stripped of its optimizer state;
//            optional: older files have none).
// Loading checks all of it; "graph", "channels" and "betas" must agree with the architecture; every
// tensor is there with dtype F32, its shape and finite values, and no other; a failure names it.
#pragma once

#include <string>

#include "dgcs/nn/factored_trainer.h"
#include "dgcs/nn/safetensors.h"

namespace dgcs::nn {

constexpr const char* kFactoredCheckpointFormat = "dgcs-factored-checkpoint";
constexpr int kFactoredCheckpointFormatVersion = 2;  // 2 added trained_steps; version 1 files still load

SafetensorsFile factored_checkpoint_to_safetensors(const FactoredCheckpoint& ckpt);
FactoredCheckpoint factored_checkpoint_from_safetensors(const SafetensorsFile& file);
void save_factored_checkpoint(const std::string& path, const FactoredCheckpoint& ckpt);  // atomic (temp file + rename)
FactoredCheckpoint load_factored_checkpoint(const std::string& path);                    // the path in messages

// The model kind of a checkpoint file: "joint" (format dgcs-checkpoint), "factored" (format
// dgcs-factored-checkpoint); throws dgcs::Error when the file is no safetensors file or has
// another or no "format".
std::string checkpoint_model_kind(const std::string& path);

// Throws dgcs::Error when the checkpoint does not fit a problem (another task, another layout, or
// a factor whose parents differ from the problem's sampling order).
void check_factored_checkpoint_matches(const FactoredCheckpoint& ckpt, const std::string& task, const std::vector<VariableInfo>& variables,
                                       const std::vector<Factor>& order);

}  // namespace dgcs::nn
