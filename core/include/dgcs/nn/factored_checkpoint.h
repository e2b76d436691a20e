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
#include "dgcs/problem/problem.h"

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
// a factor whose variable or parents differ from `order`: resuming a run of that order).
void check_factored_checkpoint_matches(const FactoredCheckpoint& ckpt, const std::string& task, const std::vector<VariableInfo>& variables,
                                       const std::vector<Factor>& order);

// The sampling order the checkpoint's factors record (variable and parents, in sampling order).
std::vector<Factor> checkpoint_sampling_order(const FactoredCheckpoint& ckpt);

// For sampling: the checkpoint fits the problem's task and layout, and its recorded order (the
// task's own or one given to `dgcs train --order`) passes check_sampling_order on this problem.
void check_factored_checkpoint_fits(const FactoredCheckpoint& ckpt, const Problem& problem);

}  // namespace dgcs::nn
