// The trained models shipped with dgcs (models/<task>.safetensors, each with a model card
// models/<task>.md): what `dgcs sample` uses when no --model is given.
#pragma once

#include <string>
#include <vector>

namespace dgcs::cli {

// The folders searched, in order: $DGCS_MODELS; <folder of this program>/../../models (the
// repository's models/ for a program in build/apps/); <folder of this program>/../share/dgcs/models
// (an installed tree).
std::vector<std::string> shipped_model_folders();
// The first <folder>/<task>.safetensors that exists; throws dgcs::Error naming the task and every
// folder searched where there is none.
std::string shipped_model(const std::string& task);
// <folder of model>/<task>-pool.npz where it exists: the Rand Data pool shipped beside a model (the
// x of `dgcs dataset pool`: solutions of the model's training set), else "".
std::string shipped_pool(const std::string& model, const std::string& task);

}  // namespace dgcs::cli
