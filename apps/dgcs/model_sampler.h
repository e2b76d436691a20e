// A trained model of either kind (joint: dgcs-checkpoint, factored: dgcs-factored-checkpoint),
// loaded for sampling on a network backend (the CPU's or the GPU's: device_option.h): `dgcs sample`
// and `dgcs evaluate` read both.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dgcs/nn/nn_backend.h"
#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/factored_checkpoint.h"
#include "dgcs/problem/problem.h"

namespace dgcs::cli {

class ModelSampler {
 public:
  // Throws dgcs::Error "--model 'PATH': ..." naming why the file is not a usable checkpoint.
  // The backend must outlive the sampler (its parameters live in the backend's memory).
  ModelSampler(const std::string& path, nn::NnBackend& backend);
  const std::string& kind() const { return kind_; }  // "joint" or "factored"
  const std::string& task() const { return task_; }
  std::int64_t iteration() const { return iteration_; }
  std::int64_t tau_numel() const;
  // Throws dgcs::Error "--model 'PATH' does not fit WHAT: ..." when the model is of another task,
  // variable layout or (factored) graph than `problem`.
  void check_fits(const Problem& problem, const std::string& what) const;
  // n seeds for one tau (host), PhiloxStream(seed, stream ...) as sample_generator / sample_factored;
  // rows first_row .. first_row + n - 1 of that sample set.
  void sample(const float* tau, int n, std::uint64_t seed, std::uint64_t stream, float* x, std::int64_t first_row = 0);
  int x_dim() const;
  // Whether the model's variables are in the objects' canonical frames (GanTrainConfig::
  // canonical_object_frames): its seeds then belong to the scene as to_canonical_object_frames
  // turns it (docs/object-frames.md).
  bool canonical_object_frames() const;

 private:
  std::string path_, kind_, task_;
  std::int64_t iteration_ = 0;
  nn::Checkpoint joint_;
  nn::FactoredCheckpoint factored_;
  nn::NnBackend& backend_;
  std::vector<nn::Array<float>> params_;
};

}  // namespace dgcs::cli
