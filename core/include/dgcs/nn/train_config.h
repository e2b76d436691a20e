// Training settings of the conditional WGAN-GP with the analytic term (eq. (6) of the paper) and
// Adam's. Defaults are those of Gulrajani et al. (WGAN-GP): Adam lr 1e-4, beta1 0, beta2 0.9,
// 5 critic steps per generator step, lambda 10. docs/nn.md says why and what each does.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dgcs::nn {

// Adam (Kingma & Ba 2015), the form torch.optim.Adam uses (no weight decay, no amsgrad):
//   t += 1; m = beta1 m + (1 - beta1) g; v = beta2 v + (1 - beta2) g^2;
//   p -= lr (m / (1 - beta1^t)) / (sqrt(v / (1 - beta2^t)) + eps).
struct AdamConfig {
  double lr = 1e-4;
  double beta1 = 0.0;
  double beta2 = 0.9;
  double eps = 1e-8;
};

// Adam's state for one flat parameter buffer: the step count t and the two moment buffers.
struct AdamState {
  std::int64_t step = 0;
  std::vector<float> m, v;
  void reset(std::int64_t n) {
    step = 0;
    m.assign(std::size_t(n), 0.f);
    v.assign(std::size_t(n), 0.f);
  }
};

struct GanTrainConfig {
  int batch = 64;
  int critic_steps = 5;         // critic updates per generator update
  double lambda_gp = 10.0;      // lambda of eq. (6)
  double beta = 0.0;            // beta of eq. (6): 0 is "Big NN", > 0 "Big NN + analytical"
  double adversarial_weight = 1.0;  // 1: eq. (6); 0: the data-free objective eq. (3) (no critic)
  AdamConfig adam_generator;
  AdamConfig adam_critic;
  std::uint64_t seed = 0;       // initialization and every draw of the run (batches, z, eps)
  // The analytic term's rows: false: scaled by their BlockInfo::scale (docs/constraints.md, "Row
  // units and scales"); true: every scale 1 (the plain ||phi||^2, as before the scales).
  bool unit_row_scales = false;
  // The variables' bounds as rows of the analytic term, each of this weight (BatchOptions::
  // bound_weights; docs/constraints.md, "The analytic term"): 0, none (checkpoints before them).
  double bound_weight = 0.0;
  // The factored model's second phase (docs/factored.md): from generator update S on (iteration
  // >= S - 1, so S = 1 is every update), each factor's generator update conditions on parents
  // sampled by the upstream generators at the start of the step instead of the data's; 0: never.
  // The joint model has no parents and refuses it.
  std::int64_t sampled_parents_from = 0;
  // The frames the model's variables are in (docs/object-frames.md): false, the scene files' own
  // object frames (checkpoints before 2026-12-25); true, the objects' canonical frames
  // (scenes/object_frames.h: yaw in (-pi/2, pi/2], which tau shows). `dgcs train --object-frames
  // canonical` trains on the dataset re-expressed in them; `dgcs sample` and `dgcs evaluate` then
  // turn each scene to its canonical frames and the model's seeds and solutions back.
  bool canonical_object_frames = false;
};

// As JSON (the checkpoint's "training_config" metadata) and back; reading names the bad field.
std::string train_config_to_json(const GanTrainConfig& config);
GanTrainConfig train_config_from_json(const std::string& text);
// Throws dgcs::Error naming the first setting out of range.
void validate_train_config(const GanTrainConfig& config);

}  // namespace dgcs::nn
