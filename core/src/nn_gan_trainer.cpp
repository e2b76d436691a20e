// GanTrainer: eq. (6) as a sequence of backend ops (dgcs/nn/gan_trainer.h).
#include "dgcs/nn/gan_trainer.h"

#include <algorithm>
#include <functional>

#include "dgcs/backend.h"
#include "dgcs/error.h"
#include "dgcs/math/philox.h"
#include "dgcs/problem/problem.h"

namespace dgcs::nn {

void GanDataset::validate(const GanModel& m) const {
  DGCS_CHECK(x.rank() == 2 && x.dim(1) == m.x_dim,
             "GanDataset: x has shape " + shape_str(x.shape()) + ", expected [n, " + std::to_string(m.x_dim) + "]");
  DGCS_CHECK(size() >= 1, "GanDataset: no solutions");
  DGCS_CHECK(std::int64_t(instance.size()) == size(), "GanDataset: one instance index per solution is needed");
  Shape ts = tau.shape();
  DGCS_CHECK(ts.size() >= 1 && Shape(ts.begin() + 1, ts.end()) == m.tau_shape,
             "GanDataset: tau has shape " + shape_str(ts) + ", expected [instances] + " + shape_str(m.tau_shape));
  for (std::size_t i = 0; i < instance.size(); ++i)
    DGCS_CHECK(instance[i] >= 0 && instance[i] < instances(),
               "GanDataset: solution " + std::to_string(i) + " names instance " + std::to_string(instance[i]) + ", out of range");
}

DeviceDataset upload_dataset(NnBackend& be, const GanModel& model, const GanDataset& data, Stream s) {
  data.validate(model);
  DeviceDataset d;
  d.n = data.size();
  d.instances = data.instances();
  d.row_dim = critic_input_dim(model.critic_input, model.x_dim);
  d.tau_numel = numel(model.tau_shape);
  d.instance = to_backend(be, data.instance, s);
  d.tau = to_backend(be, data.tau.data(), data.tau.size(), s);
  if (model.critic_input.identity()) {
    d.rows = to_backend(be, data.x.data(), data.x.size(), s);
  } else {
    const Array<float> x = to_backend(be, data.x.data(), data.x.size(), s);
    d.rows = Array<float>(be, d.n * d.row_dim);
    be.encode_rows(model.critic_input, model.x_dim, x.data(), int(d.n), d.rows.data(), s);
    be.synchronize(s);  // x goes out of scope
  }
  return d;
}

double problem_violation_sq(const Problem& problem, const double* x, double* grad) {
  const int n = problem.num_variables(), m = problem.num_constraints(), nnz = problem.jacobian_nnz();
  std::vector<double> f(static_cast<std::size_t>(m)), jac(static_cast<std::size_t>(nnz));
  std::vector<int> rows(static_cast<std::size_t>(nnz)), cols(static_cast<std::size_t>(nnz));
  problem.evaluate(x, f.data(), grad ? jac.data() : nullptr);
  // phi: equality rows as they are, inequality rows max(0, .).
  for (const BlockInfo& b : problem.blocks())
    if (b.type == ConstraintType::kInequality)
      for (int r = b.row; r < b.row + b.rows; ++r) f[std::size_t(r)] = std::max(0.0, f[std::size_t(r)]);
  double sq = 0;
  for (double v : f) sq += v * v;
  if (grad) {
    problem.jacobian_structure(rows.data(), cols.data());
    std::fill(grad, grad + n, 0.0);
    // d (phi_r^2) / dx = 2 phi_r J_r (for an inactive inequality phi_r = 0: nothing).
    for (int k = 0; k < nnz; ++k) grad[cols[std::size_t(k)]] += 2.0 * f[std::size_t(rows[std::size_t(k)])] * jac[std::size_t(k)];
  }
  return sq;
}

int canonicalize_quaternions(double* x, int x_dim, const std::vector<VariableInfo>& variables) {
  int flipped = 0;
  for (const VariableInfo& v : variables) {
    if (v.kind != "pose_wxyz") continue;
    DGCS_CHECK(v.size == 7 && v.offset >= 0 && v.offset + 7 <= x_dim,
               "canonicalize_quaternions: variable " + v.name + " (pose_wxyz) does not fit x (" + std::to_string(x_dim) + " values)");
    double* q = x + v.offset + 3;
    bool flip = q[0] < 0;
    if (q[0] == 0)
      for (int i = 1; i < 4; ++i)
        if (q[i] != 0) {
          flip = q[i] < 0;
          break;
        }
    if (flip) {
      for (int i = 0; i < 4; ++i) q[i] = -q[i];
      ++flipped;
    }
  }
  return flipped;
}

std::int64_t canonicalize_quaternions(Tensor& x, const std::vector<VariableInfo>& variables) {
  DGCS_CHECK(x.rank() == 2, "canonicalize_quaternions: x must be n x x_dim, got " + shape_str(x.shape()));
  const int d = int(x.dim(1));
  std::vector<double> row(static_cast<std::size_t>(d));
  std::int64_t flipped = 0;
  for (std::int64_t i = 0; i < x.dim(0); ++i) {
    float* r = x.data() + i * d;
    for (int k = 0; k < d; ++k) row[std::size_t(k)] = r[k];
    const int f = canonicalize_quaternions(row.data(), d, variables);
    if (f == 0) continue;
    flipped += f;
    for (int k = 0; k < d; ++k) r[k] = float(row[std::size_t(k)]);  // exact: negation of a float's value
  }
  return flipped;
}

HeldOutMetric held_out_metric(const HeldOutSet& set, int seeds_per_scene, int d,
                              const std::function<void(std::int64_t scene, float* x)>& sample) {
  DGCS_CHECK(set.scenes() >= 1 && seeds_per_scene >= 1, "evaluate_held_out: needs at least one scene and one seed per scene");
  std::vector<float> x(std::size_t(seeds_per_scene) * std::size_t(d));
  std::vector<double> xd(static_cast<std::size_t>(d)), maxv;
  HeldOutMetric m;
  double sum = 0;
  std::int64_t feasible = 0;
  for (std::int64_t s = 0; s < set.scenes(); ++s) {
    const Problem& p = *set.problems[std::size_t(s)];
    DGCS_CHECK(p.num_variables() == d, "evaluate_held_out: scene " + std::to_string(s) + "'s problem has " +
                                           std::to_string(p.num_variables()) + " variables, the model " + std::to_string(d));
    sample(s, x.data());
    for (int i = 0; i < seeds_per_scene; ++i) {
      for (int k = 0; k < d; ++k) xd[std::size_t(k)] = x[std::size_t(i) * d + k];
      sum += problem_violation_sq(p, xd.data(), nullptr);
      // a base yaw 2 pi off its bounds is the same heading: checked as the projection starts from it
      const double v = check_violation(p, wrap_seed_yaws(p, xd).data()).max_violation();
      maxv.push_back(v);
      feasible += v <= kFeasibilityTolerance;
    }
  }
  m.seeds = std::int64_t(maxv.size());
  m.mean_sq = sum / double(m.seeds);
  m.feasible_fraction = double(feasible) / double(m.seeds);
  std::sort(maxv.begin(), maxv.end());
  const std::size_t h = maxv.size() / 2;
  m.median_max_violation = maxv.size() % 2 ? maxv[h] : 0.5 * (maxv[h - 1] + maxv[h]);
  return m;
}

HeldOutMetric evaluate_held_out(NnBackend& backend, const GanModel& model, const float* gparams, const HeldOutSet& set,
                                int seeds_per_scene, std::uint64_t seed) {
  DGCS_CHECK(set.scenes() >= 1 && seeds_per_scene >= 1, "evaluate_held_out: needs at least one scene and one seed per scene");
  const std::int64_t tau_n = numel(model.tau_shape);
  DGCS_CHECK(set.tau.rank() >= 1 && set.tau.dim(0) == set.scenes() && set.tau.size() == set.scenes() * tau_n,
             "evaluate_held_out: tau has shape " + shape_str(set.tau.shape()) + ", expected [" + std::to_string(set.scenes()) +
                 "] + " + shape_str(model.tau_shape));
  return held_out_metric(set, seeds_per_scene, model.x_dim, [&](std::int64_t s, float* x) {
    sample_generator(backend, model, gparams, set.tau.data() + s * tau_n, seeds_per_scene, seed, kHeldOutStream + std::uint64_t(s), x);
  });
}

NetState make_net_state(NnBackend& be, const std::vector<float>& params, Stream s) {
  AdamState a;
  a.reset(std::int64_t(params.size()));
  return make_net_state(be, params, a, s);
}

NetState make_net_state(NnBackend& be, const std::vector<float>& params, const AdamState& adam, Stream s) {
  DGCS_CHECK(adam.m.size() == params.size() && adam.v.size() == params.size(), "make_net_state: Adam's moments do not fit the parameters");
  NetState st;
  st.params = to_backend(be, params, s);
  st.grads = zeros<float>(be, std::int64_t(params.size()), s);
  st.adam_m = to_backend(be, adam.m, s);
  st.adam_v = to_backend(be, adam.v, s);
  st.adam_step = to_backend(be, &adam.step, 1, s);
  return st;
}

std::vector<float> params_to_host(const NetState& state, Stream s) { return to_host(state.params, s); }

AdamState adam_to_host(const NetState& state, Stream s) {
  AdamState a;
  a.m = to_host(state.adam_m, s);
  a.v = to_host(state.adam_v, s);
  a.step = to_host(state.adam_step, s).at(0);
  return a;
}

GanTrainer::GanTrainer(GanModel model, GanTrainConfig config, NnBackend& backend, const GanDataset& data, const ProblemBatch* phi,
                       Replica replica)
    : model_(std::move(model)), config_(config), backend_(backend), phi_(phi), replica_(replica) {
  check(data);
  std::vector<float> g(std::size_t(conditional_param_count(model_.generator))), d(std::size_t(conditional_param_count(model_.critic)));
  init_params(model_.generator, config_.seed, kInitStreamGenerator, g.data());
  init_params(model_.critic, config_.seed, kInitStreamCritic, d.data());
  g_ = make_net_state(backend_, g, stream_);
  d_ = make_net_state(backend_, d, stream_);
  data_ = upload_dataset(backend_, model_, data, stream_);
  allocate();
}

GanTrainer::GanTrainer(const Checkpoint& c, NnBackend& backend, const GanDataset& data, const ProblemBatch* phi, Replica replica)
    : model_(c.model), config_(c.config), backend_(backend), phi_(phi), replica_(replica) {
  DGCS_CHECK(c.has_training_state, "GanTrainer: the checkpoint holds no training state to resume from");
  check(data);
  DGCS_CHECK(c.generator.size() == std::size_t(conditional_param_count(model_.generator)) && c.generator_adam.m.size() == c.generator.size() &&
                 c.generator_adam.v.size() == c.generator.size() &&
                 c.critic.size() == std::size_t(conditional_param_count(model_.critic)) && c.critic_adam.m.size() == c.critic.size() &&
                 c.critic_adam.v.size() == c.critic.size(),
             "GanTrainer: the checkpoint's buffers do not fit its architecture");
  g_ = make_net_state(backend_, c.generator, c.generator_adam, stream_);
  d_ = make_net_state(backend_, c.critic, c.critic_adam, stream_);
  iteration_ = c.iteration;
  data_ = upload_dataset(backend_, model_, data, stream_);
  allocate();
}

void GanTrainer::check(const GanDataset& data) const {
  validate_model(model_);
  validate_train_config(config_);
  DGCS_CHECK(config_.sampled_parents_from == 0, "GanTrainer: the joint model has no parents to sample (sampled_parents_from is the factored model's)");
  data.validate(model_);
  (void)local_batch(config_.batch, replica_);
  DGCS_CHECK(phi_ != nullptr || config_.beta == 0.0, "GanTrainer: beta > 0 needs an analytic term");
  DGCS_CHECK(phi_ == nullptr || phi_->num_variables() == model_.x_dim,
             "GanTrainer: the analytic term's problems have " + std::to_string(phi_ ? phi_->num_variables() : 0) +
                 " variables, the model's x " + std::to_string(model_.x_dim));
  DGCS_CHECK(phi_ == nullptr || phi_->instances() == data.instances(),
             "GanTrainer: the analytic term has " + std::to_string(phi_ ? phi_->instances() : 0) + " problems, the data " +
                 std::to_string(data.instances()) + " instances");
}

void GanTrainer::allocate() {
  local_batch_ = local_batch(config_.batch, replica_);
  const int B = local_batch_;
  const std::int64_t cd = critic_input_dim(model_.critic_input, model_.x_dim);
  it_ = to_backend(backend_, &iteration_, 1, stream_);
  gctx_ = backend_.make_context(model_.generator, B);
  dctx_ = backend_.make_context(model_.critic, B);
  ws_ = backend_.make_workspace();
  rows_ = Array<int>(backend_, B);
  inst_ = Array<int>(backend_, B);
  c_real_ = Array<float>(backend_, B * cd);
  tau_ = Array<float>(backend_, B * data_.tau_numel);
  z_ = Array<float>(backend_, std::int64_t(B) * model_.z_dim);
  x_fake_ = Array<float>(backend_, std::int64_t(B) * model_.x_dim);
  c_fake_ = Array<float>(backend_, B * cd);
  eps_ = Array<float>(backend_, B);
  critic_values_ = zeros<CriticLossValues>(backend_, 1, stream_);
  gen_values_ = zeros<GeneratorLossValues>(backend_, 1, stream_);
}

Checkpoint GanTrainer::checkpoint(const std::string& task, const std::vector<VariableInfo>& variables) const {
  Checkpoint c;
  c.model = model_;
  c.task = task;
  c.variables = variables;
  c.config = config_;
  c.generator = params_to_host(g_, stream_);
  c.critic = params_to_host(d_, stream_);
  c.has_training_state = true;
  c.iteration = to_host(it_, stream_).at(0);  // the device counter: right after graph replays too
  c.generator_adam = adam_to_host(g_, stream_);
  c.critic_adam = adam_to_host(d_, stream_);
  return c;
}

// Draws of step `iteration` (train_stream(iteration, k)): critic update j takes k = 4j (rows),
// 4j + 1 (z), 4j + 2 (eps); the generator update k = 252 (rows), 253 (z). A data-parallel
// replica draws its slice of each (rows first0 .. first0 + B - 1) and averages the gradients
// and the loss values with the other replicas (data_parallel.h).
void GanTrainer::enqueue_step() {
  const int B = local_batch_;
  const std::int64_t first = std::int64_t(replica_.rank()) * B;
  const DrawStream at{0, it_.data()};
  GradientReducer* reduce = replica_.reducer;
  const float* x_fake_for_critic = model_.critic_input.identity() ? x_fake_.data() : c_fake_.data();
  static_assert(sizeof(CriticLossValues) == 5 * sizeof(float) && sizeof(GeneratorLossValues) == 3 * sizeof(float),
                "the loss values are averaged over replicas as arrays of floats");
  if (config_.adversarial_weight > 0) {
    for (int j = 0; j < config_.critic_steps; ++j) {
      backend_.draw_rows(data_, config_.seed, at, 4 * j, first, B, rows_.data(), inst_.data(), c_real_.data(), tau_.data(), stream_);
      backend_.draw_normal(config_.seed, at, 4 * j + 1, first * model_.z_dim, z_.size(), z_.data(), stream_);
      backend_.forward(model_.generator, g_.params.data(), z_.data(), tau_.data(), B, *gctx_, *ws_, stream_);
      // the generator's rows, copied out of the context (or encoded) for the loss
      if (model_.critic_input.identity())
        backend_.copy(x_fake_.data(), gctx_->output(), sizeof(float) * std::size_t(x_fake_.size()), stream_);
      else
        backend_.encode_rows(model_.critic_input, model_.x_dim, gctx_->output(), B, c_fake_.data(), stream_);
      backend_.draw_uniform(config_.seed, at, 4 * j + 2, first, B, eps_.data(), stream_);
      backend_.critic_loss_grad(model_.critic, d_, c_real_.data(), x_fake_for_critic, eps_.data(), tau_.data(), B,
                                float(config_.lambda_gp), critic_values_.data(), *ws_, stream_);
      if (reduce) reduce->mean(d_.grads.data(), d_.grads.size(), stream_);
      backend_.adam_step(config_.adam_critic, d_, stream_);
    }
    if (reduce) reduce->mean(reinterpret_cast<float*>(critic_values_.data()), 5, stream_);
  }
  // The generator update: the instances (tau) drawn like the data's, z fresh.
  backend_.draw_rows(data_, config_.seed, at, 252, first, B, rows_.data(), inst_.data(), nullptr, tau_.data(), stream_);
  backend_.draw_normal(config_.seed, at, 253, first * model_.z_dim, z_.size(), z_.data(), stream_);
  backend_.generator_loss_grad(model_, g_, d_.params.data(), z_.data(), tau_.data(), inst_.data(), B, phi_, config_.beta,
                               config_.adversarial_weight, *gctx_, *dctx_, gen_values_.data(), *ws_, stream_);
  if (reduce) {
    reduce->mean(g_.grads.data(), g_.grads.size(), stream_);
    reduce->mean(reinterpret_cast<float*>(gen_values_.data()), 3, stream_);
  }
  backend_.adam_step(config_.adam_generator, g_, stream_);
  backend_.advance(it_.data(), stream_);
  ++iteration_;
}

std::int64_t GanTrainer::sync_iteration() {
  iteration_ = to_host(it_, stream_).at(0);
  return iteration_;
}

GanStepLog GanTrainer::last_log() {
  GanStepLog log;
  log.iteration = sync_iteration();
  const GeneratorLossValues g = to_host(gen_values_, stream_).at(0);
  if (config_.adversarial_weight > 0) log.critic = to_host(critic_values_, stream_).at(0);
  log.gen_adversarial = g.adversarial;
  log.gen_analytic = g.analytic;
  log.gen_loss = g.loss;
  return log;
}

GanStepLog GanTrainer::step() {
  enqueue_step();
  return last_log();
}

void sample_generator(NnBackend& be, const GanModel& model, const float* gparams, const float* tau, int n, std::uint64_t seed,
                      std::uint64_t stream, float* x, int chunk, std::int64_t first_row) {
  DGCS_CHECK(n >= 0 && chunk >= 1 && first_row >= 0, "sample_generator: n >= 0, chunk >= 1 and first_row >= 0 needed");
  if (n == 0) return;
  const Stream st;
  const int rows = std::min(chunk, n);
  const Array<float> tau_b = to_backend(be, tau, numel(model.tau_shape), st);
  Array<float> z(be, std::int64_t(rows) * model.z_dim);
  std::unique_ptr<Workspace> ws = be.make_workspace();
  std::unique_ptr<NetContext> full = be.make_context(model.generator, rows), tail;
  for (int at = 0; at < n; at += chunk) {
    const int b = std::min(chunk, n - at);
    NetContext* ctx = full.get();
    if (b != rows) {
      tail = be.make_context(model.generator, b);
      ctx = tail.get();
    }
    be.draw_normal(seed, DrawStream{stream, nullptr}, 0, (first_row + at) * model.z_dim, std::int64_t(b) * model.z_dim, z.data(), st);
    be.forward(model.generator, gparams, z.data(), tau_b.data(), 1, *ctx, *ws, st);
    be.download(x + std::int64_t(at) * model.x_dim, ctx->output(), sizeof(float) * std::size_t(b) * std::size_t(model.x_dim), st);
  }
}

}  // namespace dgcs::nn
