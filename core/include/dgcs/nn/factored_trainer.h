// Training and ancestral sampling of the factored model (dgcs/nn/factored_model.h) on an
// NnBackend (docs/factored.md). Per factor v, every step: config.critic_steps critic updates on
// the data's conditionals (real (c(x_v), c(x_Pa)) of one data row, fake (c(G_v(z, c(x_Pa))),
// c(x_Pa)) of the same row: the interpolation moves x_v only), then one generator update
//   L_v = -w E D_v(c(G_v(z; tau[C_v], c(x_Pa))), c(x_Pa)) + beta_v E ||phi_v(x with x_v = G_v(..))||^2
// with phi_v the blocks whose last-sampled variable is v (a ProblemBatch prepared with
// factor_block_weight). Each factor holds its own contexts, workspace and buffers, so all factors'
// ops are in flight together (one stream each on the GPU). Second phase (config.sampled_parents_from
// = S > 0: from update S on): at the start of the step one ancestral pass of all factors on common
// rows draws every variable; each factor's generator update then conditions on its parents from
// that pass (adversarial and analytic terms alike; no gradient into the upstream factors), its
// critic still on the data's conditionals. Draws: factor k uses
// PhiloxStream(seed, (k + 1) 2^40 + train_stream(iteration, j)) with the joint trainer's j.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dgcs/nn/data_parallel.h"
#include "dgcs/nn/factored_model.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/nn/nn_backend.h"
#include "dgcs/nn/train_config.h"

namespace dgcs {
class ProblemBatch;
}

namespace dgcs::nn {

// A factored model's whole state (the checkpoint, dgcs/nn/factored_checkpoint.h).
struct FactoredCheckpoint {
  FactoredModel model;
  std::string task;
  std::vector<VariableInfo> variables;
  GanTrainConfig config;                              // batch, critic steps, lambda, Adam, seed, w (beta: unused)
  std::vector<std::vector<float>> generator, critic;  // per factor
  bool has_training_state = false;
  std::int64_t iteration = 0;
  std::vector<AdamState> generator_adam, critic_adam;  // per factor
};

struct FactorStepLog {
  CriticLossValues critic;
  GeneratorLossValues generator;  // loss = w adversarial + beta_v analytic
};
struct FactoredStepLog {
  std::int64_t iteration = 0;
  std::vector<FactorStepLog> factors;
  double critic_loss = 0, gen_adversarial = 0, gen_analytic = 0, gen_loss = 0;  // sums over the factors
};

// The Philox stream base of factor k's training draws.
inline std::uint64_t factor_stream_base(std::size_t k) { return std::uint64_t(k + 1) << 40; }

class FactoredTrainer {
 public:
  // phi: one ProblemBatch per factor (nullptr where beta_v = 0 is allowed), each prepared with
  // factor_block_weight of its variable over the data's instances. Backend and phi outlive the trainer.
  // replica: this trainer's place in a data-parallel run (data_parallel.h), as GanTrainer's: every
  // factor computes config.batch / world rows, its gradients and loss values averaged.
  FactoredTrainer(FactoredModel model, GanTrainConfig config, NnBackend& backend, const GanDataset& data,
                  std::vector<const ProblemBatch*> phi, Replica replica = {});
  FactoredTrainer(const FactoredCheckpoint& ckpt, NnBackend& backend, const GanDataset& data, std::vector<const ProblemBatch*> phi,
                  Replica replica = {});
  ~FactoredTrainer();

  FactoredStepLog step();
  void enqueue_step();
  FactoredStepLog last_log();

  std::int64_t iteration() const { return iteration_; }
  const FactoredModel& model() const { return model_; }
  const GanTrainConfig& config() const { return config_; }
  std::vector<const float*> generator_params() const;  // backend memory, per factor
  FactoredCheckpoint checkpoint(const std::string& task, const std::vector<VariableInfo>& variables) const;

  // For gradient checks: factor k's generator loss w (-E D_v) + beta_v E ||phi_v||^2 on the
  // generator update's draws of the current iteration, its gradient into the factor's gradient
  // buffer (generator_grads); nothing is updated, the iteration stays.
  float generator_loss_grad(std::size_t k);
  std::vector<float> generator_grads(std::size_t k) const;
  std::vector<float> generator_params_host(std::size_t k) const;
  void set_generator_params(std::size_t k, const std::vector<float>& params);

 private:
  struct Factor;
  void setup(const GanDataset& data);
  void enqueue_factor(std::size_t k);
  void generate(std::size_t k, int jr, int jz, bool sampled = false);
  void generator_grad(std::size_t k);
  bool sampled_phase() const;   // config_.sampled_parents_from reached at this step
  void sample_parents_chain();  // the second phase's ancestral pass into xs_

  FactoredModel model_;
  GanTrainConfig config_;
  NnBackend& backend_;
  std::vector<const ProblemBatch*> phi_;
  Replica replica_;
  int local_batch_ = 0;  // config_.batch / replica_.world()
  std::int64_t iteration_ = 0;
  Array<std::int64_t> it_;
  Array<float> x_;  // the data rows (raw x), n x x_dim
  Array<float> xs_;  // the second phase: the chain's x on the step's common rows (local batch x x_dim)
  std::vector<std::unique_ptr<Factor>> f_;
};

// n ancestral samples for one instance (tau: host, the full tau_shape): factor k's z from
// PhiloxStream(seed, stream + k 2^48) (n x z_dim normals in order), x (n x x_dim, host) in
// chunks of `chunk` rows. gparams: each factor's generator parameters in backend memory.
// first_row: rows first_row .. first_row + n - 1 of the sample set (as sample_generator's).
void sample_factored(NnBackend& backend, const FactoredModel& model, const std::vector<const float*>& gparams, const float* tau,
                     int n, std::uint64_t seed, std::uint64_t stream, float* x, int chunk = 256, std::int64_t first_row = 0);

// n samples of factor k alone given its parents' values: parents (host, n x parent_dim(), the
// parents' values packed in the graph's order), z from PhiloxStream(seed, stream) (n x z_dim
// normals), x_v (host, n x size). The conditional x_v | x_Pa that ancestral sampling draws from.
void sample_factor(NnBackend& backend, const FactoredModel& model, std::size_t k, const float* gparams, const float* tau,
                   const float* parents, int n, std::uint64_t seed, std::uint64_t stream, float* x_v);

// The held-out metric (gan_trainer.h's, the same z streams per scene) of the factored model.
HeldOutMetric evaluate_held_out(NnBackend& backend, const FactoredModel& model, const std::vector<const float*>& gparams,
                                const HeldOutSet& set, int seeds_per_scene, std::uint64_t seed);

}  // namespace dgcs::nn
