// Training per eq. (6) of the paper on an NnBackend (nn_backend.h):
//   min_G max_D  E D(x, tau) - E D(G(z, tau), tau) - lambda E (||grad_c D(c^)|| - 1)^2
//                + beta E ||phi(G(z, tau); tau)||^2,
// critic_steps critic updates per generator update, Adam for both. The critic sees rows in its
// input form c = enc(x) (model.h CriticInput; the identity by default); phi is a ProblemBatch
// (dgcs/backend.h) on the generator's x. The trainer only orchestrates: every step is a sequence
// of backend ops on backend memory (parameters, gradients, Adam's state, the dataset, the batch),
// with no host arithmetic between them; the loss values are read back once a step. Every draw
// comes from PhiloxStream(config.seed, stream) with fixed stream numbers (docs/nn.md), so a run is
// repeatable from its seed on every backend and a resumed run continues with the draws an
// uninterrupted one would make.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dgcs/nn/checkpoint.h"
#include "dgcs/nn/data_parallel.h"
#include "dgcs/nn/model.h"
#include "dgcs/nn/nn_backend.h"
#include "dgcs/nn/tensor.h"
#include "dgcs/nn/train_config.h"

namespace dgcs {
class Problem;
class ProblemBatch;
}  // namespace dgcs

namespace dgcs::nn {

// Reference solutions and the instances (scene images) they solve, on the host.
struct GanDataset {
  Tensor x;                   // [n][x_dim]
  std::vector<int> instance;  // [n]: the row of `tau` that solution i belongs to
  Tensor tau;                 // [instances][tau_shape...]
  std::int64_t size() const { return x.rank() ? x.dim(0) : 0; }
  std::int64_t instances() const { return tau.rank() ? tau.dim(0) : 0; }
  // Throws dgcs::Error unless the shapes fit the model and every instance index is in range.
  void validate(const GanModel& model) const;
};

// The dataset in backend memory, rows in the critic's input form (encoded on the backend).
DeviceDataset upload_dataset(NnBackend& be, const GanModel& model, const GanDataset& data, Stream s = {});

// ||phi(x)||^2 of a Problem and its gradient 2 J^T phi (ineq rows as max(0, phi)), from its exact
// Jacobian, in double, unscaled rows. The held-out metric's measure. Returns the squared norm.
double problem_violation_sq(const Problem& problem, const double* x, double* grad);

// Canonical quaternion signs (docs/nn.md, "The data"): q and -q are the same rotation, and a
// dataset's solutions carry whichever sign the projection ended at; the critic would see that
// arbitrary sign. For every "pose_wxyz" variable (position, then quat_wxyz) of `variables`, each
// row of x (n x x_dim) whose quaternion has w < 0 is replaced by -q; with w == 0 exactly, the first
// non-zero of (x, y, z) is made positive. Afterwards every quaternion has w >= 0 (the hemisphere
// the data keep). Returns the number of quaternions flipped. Throws if a variable does not fit x.
std::int64_t canonicalize_quaternions(Tensor& x, const std::vector<VariableInfo>& variables);
// The same for one row of doubles (x_dim values); returns the number flipped (0 .. #poses).
int canonicalize_quaternions(double* x, int x_dim, const std::vector<VariableInfo>& variables);

// The held-out metric (docs/nn.md, "The held-out metric"): the generator's seeds on fixed scenes
// the training never sees. For scene s, n seeds G(z, tau_s) with z from
// PhiloxStream(seed, kHeldOutStream + s) (the same z at every evaluation, so that the metric moves
// only with the parameters):
//   mean_sq              mean over all seeds of ||phi(x)||^2, the paper's phi (inequality rows as
//                        max(0, phi); problem_violation_sq, unscaled rows);
//   median_max_violation the median over all seeds of check_violation(problem, wrap_seed_yaws(x)).max_violation()
//                        (a base yaw 2 pi off its bounds is the same heading):
//                        the largest row violation (equality |phi|, inequality max(0, phi), bounds),
//                        what `dgcs sample` calls feasible when <= 1e-6.
struct HeldOutSet {
  Tensor tau;                             // [scenes][tau_shape...]
  std::vector<const Problem*> problems;   // one per scene (not owned)
  std::int64_t scenes() const { return std::int64_t(problems.size()); }
};
struct HeldOutMetric {
  double mean_sq = 0;
  double median_max_violation = 0;
  double feasible_fraction = 0;  // seeds with max_violation <= kFeasibilityTolerance (unprojected)
  std::int64_t seeds = 0;        // scenes x seeds per scene
};
constexpr std::uint64_t kHeldOutStream = std::uint64_t(3) << 62;
// gparams: the generator's parameters in backend memory.
HeldOutMetric evaluate_held_out(NnBackend& backend, const GanModel& model, const float* gparams, const HeldOutSet& set,
                                int seeds_per_scene, std::uint64_t seed);

// The metric's arithmetic for any sampler: sample(scene, x) writes seeds_per_scene rows of x_dim
// values for scene `scene` (what evaluate_held_out does with the joint generator).
HeldOutMetric held_out_metric(const HeldOutSet& set, int seeds_per_scene, int x_dim,
                              const std::function<void(std::int64_t scene, float* x)>& sample);

// Streams of the run's draws (PhiloxStream(seed, stream)).
constexpr std::uint64_t kInitStreamGenerator = std::uint64_t(1) << 62;
constexpr std::uint64_t kInitStreamCritic = (std::uint64_t(1) << 62) + (std::uint64_t(1) << 32);
inline std::uint64_t train_stream(std::int64_t iteration, int k) { return std::uint64_t(iteration) * 256u + std::uint64_t(k); }

struct GanStepLog {
  std::int64_t iteration = 0;      // after the step
  CriticLossValues critic;         // of the last critic update
  float gen_adversarial = 0;       // -E D(G(z))
  float gen_analytic = 0;          // E ||phi(G(z))||^2 (0 without an analytic term)
  float gen_loss = 0;
};

class GanTrainer {
 public:
  // A fresh run: parameters initialized from config.seed. phi may be null (no analytic term; then
  // config.beta must be 0); it must be prepared on a constraint backend whose memory the network
  // backend's ops can read (the CPU with the CPU, CUDA with CUDA). The backend and phi must
  // outlive the trainer; the data are uploaded.
  // replica: this trainer's place in a data-parallel run (data_parallel.h): config.batch is the
  // whole batch, this replica computes batch / world of its rows; none: a plain run.
  GanTrainer(GanModel model, GanTrainConfig config, NnBackend& backend, const GanDataset& data, const ProblemBatch* phi,
             Replica replica = {});
  // Resumes from a checkpoint with a training state (a checkpoint of any replica count: its batch
  // is the whole batch).
  GanTrainer(const Checkpoint& ckpt, NnBackend& backend, const GanDataset& data, const ProblemBatch* phi, Replica replica = {});

  // One generator update, after config.critic_steps critic updates; reads the losses back.
  GanStepLog step();
  // The same ops without reading anything back (what a captured step runs).
  void enqueue_step();
  // The losses of the last enqueued step (synchronizes; also sync_iteration()).
  GanStepLog last_log();

  // The steps done: a host mirror of the counter in backend memory that the draws read. step()
  // and enqueue_step() advance both; a replayed CUDA graph (dgcs/kernels/nn_graph.h) advances
  // only the device counter: sync_iteration() reads it back into the mirror and returns it.
  std::int64_t iteration() const { return iteration_; }
  std::int64_t sync_iteration();
  const GanModel& model() const { return model_; }
  const GanTrainConfig& config() const { return config_; }
  const Replica& replica() const { return replica_; }
  NnBackend& backend() const { return backend_; }
  Stream stream() const { return stream_; }
  const NetState& generator() const { return g_; }
  const NetState& critic() const { return d_; }
  std::vector<float> generator_params() const { return params_to_host(g_, stream_); }
  std::vector<float> critic_params() const { return params_to_host(d_, stream_); }
  // The whole state, to save and resume.
  Checkpoint checkpoint(const std::string& task, const std::vector<VariableInfo>& variables) const;

 private:
  void check(const GanDataset& data) const;
  void allocate();

  GanModel model_;
  GanTrainConfig config_;
  NnBackend& backend_;
  const ProblemBatch* phi_;
  Replica replica_;
  int local_batch_ = 0;  // config_.batch / replica_.world()
  Stream stream_;
  DeviceDataset data_;
  NetState g_, d_;
  std::int64_t iteration_ = 0;          // host mirror of it_ (advanced with it)
  Array<std::int64_t> it_;              // the iteration counter the draws read
  std::unique_ptr<NetContext> gctx_, dctx_;
  std::unique_ptr<Workspace> ws_;
  // Per-step buffers (batch rows).
  Array<int> rows_, inst_;
  Array<float> c_real_, tau_, z_, x_fake_, c_fake_, eps_;
  Array<CriticLossValues> critic_values_;
  Array<GeneratorLossValues> gen_values_;
};

// n samples of G for one instance: z drawn from PhiloxStream(seed, stream) (n x z_dim normals in
// order), x (n x x_dim, host) computed in chunks of `chunk` rows; the encoder runs once per chunk
// on the one tau (host, tau_shape). gparams: backend memory. first_row: these are rows
// first_row .. first_row + n - 1 of the stream's samples (their z), so that several devices can
// each draw a slice of one sample set (a slice starting at a multiple of `chunk` gives the same
// bits on the same kind of device as the whole run).
void sample_generator(NnBackend& backend, const GanModel& model, const float* gparams, const float* tau, int n,
                      std::uint64_t seed, std::uint64_t stream, float* x, int chunk = 256, std::int64_t first_row = 0);

}  // namespace dgcs::nn
