#include "model_sampler.h"

#include <filesystem>

#include "dgcs/error.h"
#include "dgcs/nn/gan_trainer.h"

namespace dgcs::cli {

ModelSampler::ModelSampler(const std::string& path, nn::NnBackend& backend) : path_(path), backend_(backend) {
  if (!std::filesystem::is_regular_file(path)) throw Error("--model '" + path + "': no such file");
  try {
    kind_ = nn::checkpoint_model_kind(path);
    if (kind_ == "joint") {
      joint_ = nn::load_checkpoint(path);
      task_ = joint_.task;
      iteration_ = joint_.iteration;
      params_.push_back(nn::to_backend(backend_, joint_.generator));
    } else {
      factored_ = nn::load_factored_checkpoint(path);
      task_ = factored_.task;
      iteration_ = factored_.iteration;
      for (const auto& g : factored_.generator) params_.push_back(nn::to_backend(backend_, g));
    }
  } catch (const Error& e) {
    throw Error("--model '" + path + "': not a usable dgcs checkpoint: " + e.what());
  }
}

std::int64_t ModelSampler::tau_numel() const {
  return nn::numel(kind_ == "joint" ? joint_.model.tau_shape : factored_.model.tau_shape);
}
int ModelSampler::x_dim() const { return kind_ == "joint" ? joint_.model.x_dim : factored_.model.x_dim; }

bool ModelSampler::canonical_object_frames() const {
  return kind_ == "joint" ? joint_.config.canonical_object_frames : factored_.config.canonical_object_frames;
}

void ModelSampler::check_fits(const Problem& problem, const std::string& what) const {
  try {
    if (kind_ == "joint")
      nn::check_checkpoint_matches(joint_, problem.task(), problem.variables());
    else
      nn::check_factored_checkpoint_fits(factored_, problem);
  } catch (const Error& e) {
    throw Error("--model '" + path_ + "' does not fit " + what + ": " + e.what());
  }
}

void ModelSampler::sample(const float* tau, int n, std::uint64_t seed, std::uint64_t stream, float* x, std::int64_t first_row) {
  if (kind_ == "joint") {
    nn::sample_generator(backend_, joint_.model, params_[0].data(), tau, n, seed, stream, x, 256, first_row);
  } else {
    std::vector<const float*> p;
    for (const auto& a : params_) p.push_back(a.data());
    nn::sample_factored(backend_, factored_.model, p, tau, n, seed, stream, x, 256, first_row);
  }
}

}  // namespace dgcs::cli
