#include "dgcs/nn/gan_trainer.h"

#include <algorithm>
#include <cmath>

#include "dgcs/error.h"
#include "dgcs/math/philox.h"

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

HeldOutMetric evaluate_held_out(NnBackend& backend, const GanModel& model, const float* gparams, const HeldOutSet& set,
                                int seeds_per_scene, std::uint64_t seed) {
  DGCS_CHECK(set.scenes() >= 1 && seeds_per_scene >= 1, "evaluate_held_out: needs at least one scene and one seed per scene");
  const std::int64_t tau_n = numel(model.tau_shape);
  DGCS_CHECK(set.tau.rank() >= 1 && set.tau.dim(0) == set.scenes() && set.tau.size() == set.scenes() * tau_n,
             "evaluate_held_out: tau has shape " + shape_str(set.tau.shape()) + ", expected [" + std::to_string(set.scenes()) +
                 "] + " + shape_str(model.tau_shape));
  const int d = model.x_dim;
  std::vector<float> x(std::size_t(seeds_per_scene) * std::size_t(d));
  std::vector<double> xd(static_cast<std::size_t>(d)), maxv;
  HeldOutMetric m;
  double sum = 0;
  std::int64_t feasible = 0;
  for (std::int64_t s = 0; s < set.scenes(); ++s) {
    const Problem& p = *set.problems[std::size_t(s)];
    DGCS_CHECK(p.num_variables() == d, "evaluate_held_out: scene " + std::to_string(s) + "'s problem has " +
                                           std::to_string(p.num_variables()) + " variables, the model " + std::to_string(d));
    sample_generator(backend, model, gparams, set.tau.data() + s * tau_n, seeds_per_scene, seed, kHeldOutStream + std::uint64_t(s),
                     x.data());
    for (int i = 0; i < seeds_per_scene; ++i) {
      for (int k = 0; k < d; ++k) xd[std::size_t(k)] = x[std::size_t(i) * d + k];
      sum += problem_violation_sq(p, xd.data(), nullptr);
      const double v = check_violation(p, xd.data()).max_violation();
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

GanTrainer::GanTrainer(GanModel model, GanTrainConfig config, NnBackend& backend, const GanDataset& data, const AnalyticTerm* phi)
    : model_(std::move(model)), config_(config), backend_(backend), data_(data), phi_(phi) {
  check();
  g_.resize(std::size_t(conditional_param_count(model_.generator)));
  d_.resize(std::size_t(conditional_param_count(model_.critic)));
  init_params(model_.generator, config_.seed, kInitStreamGenerator, g_.data());
  init_params(model_.critic, config_.seed, kInitStreamCritic, d_.data());
  g_adam_.reset(std::int64_t(g_.size()));
  d_adam_.reset(std::int64_t(d_.size()));
}

GanTrainer::GanTrainer(const Checkpoint& c, NnBackend& backend, const GanDataset& data, const AnalyticTerm* phi)
    : model_(c.model), config_(c.config), backend_(backend), data_(data), phi_(phi) {
  DGCS_CHECK(c.has_training_state, "GanTrainer: the checkpoint holds no training state to resume from");
  check();
  g_ = c.generator;
  d_ = c.critic;
  g_adam_ = c.generator_adam;
  d_adam_ = c.critic_adam;
  iteration_ = c.iteration;
  DGCS_CHECK(g_.size() == std::size_t(conditional_param_count(model_.generator)) && g_adam_.m.size() == g_.size() &&
                 g_adam_.v.size() == g_.size() && d_.size() == std::size_t(conditional_param_count(model_.critic)) &&
                 d_adam_.m.size() == d_.size() && d_adam_.v.size() == d_.size(),
             "GanTrainer: the checkpoint's buffers do not fit its architecture");
}

void GanTrainer::check() const {
  validate_model(model_);
  validate_train_config(config_);
  data_.validate(model_);
  DGCS_CHECK(phi_ != nullptr || config_.beta == 0.0, "GanTrainer: beta > 0 needs an analytic term");
}

Checkpoint GanTrainer::checkpoint(const std::string& task, const std::vector<VariableInfo>& variables) const {
  Checkpoint c;
  c.model = model_;
  c.task = task;
  c.variables = variables;
  c.config = config_;
  c.generator = g_;
  c.critic = d_;
  c.has_training_state = true;
  c.iteration = iteration_;
  c.generator_adam = g_adam_;
  c.critic_adam = d_adam_;
  return c;
}

// Draws batch indices from stream, and z from stream + 1; gathers x_real, tau and instances.
void GanTrainer::draw_batch(std::uint64_t stream) {
  const int B = config_.batch;
  const std::int64_t tau_n = numel(model_.tau_shape);
  idx_.resize(std::size_t(B));
  inst_.resize(std::size_t(B));
  x_real_.resize(std::size_t(B) * model_.x_dim);
  tau_.resize(std::size_t(B * tau_n));
  z_.resize(std::size_t(B) * model_.z_dim);
  PhiloxStream pick(config_.seed, stream);
  for (int b = 0; b < B; ++b) {
    const int i = int(pick.below(std::uint32_t(data_.size())));
    idx_[std::size_t(b)] = i;
    inst_[std::size_t(b)] = data_.instance[std::size_t(i)];
    std::copy(data_.x.data() + std::int64_t(i) * model_.x_dim, data_.x.data() + std::int64_t(i + 1) * model_.x_dim,
              x_real_.begin() + std::int64_t(b) * model_.x_dim);
    const float* t = data_.tau.data() + std::int64_t(inst_[std::size_t(b)]) * tau_n;
    std::copy(t, t + tau_n, tau_.begin() + std::int64_t(b) * tau_n);
  }
  PhiloxStream zs(config_.seed, stream + 1);
  for (float& v : z_) v = float(zs.normal());
}

GanStepLog GanTrainer::step() {
  const int B = config_.batch;
  const std::int64_t ng = std::int64_t(g_.size()), nd = std::int64_t(d_.size());
  GanStepLog log;
  x_fake_.resize(std::size_t(B) * model_.x_dim);
  grad_d_.resize(std::size_t(nd));
  grad_g_.resize(std::size_t(ng));
  const bool adversarial = config_.adversarial_weight > 0;
  if (adversarial) {
    for (int j = 0; j < config_.critic_steps; ++j) {
      const std::uint64_t s = train_stream(iteration_, 4 * j);
      draw_batch(s);
      backend_.generator_forward(model_.generator, g_.data(), z_.data(), tau_.data(), B, x_fake_.data());
      eps_.resize(std::size_t(B));
      PhiloxStream es(config_.seed, s + 2);
      for (float& e : eps_) e = float(es.uniform());
      log.critic = backend_.critic_loss_grad(model_.critic, d_.data(), x_real_.data(), x_fake_.data(), eps_.data(), tau_.data(), B,
                                             float(config_.lambda_gp), grad_d_.data());
      backend_.adam_step(config_.adam_critic, d_adam_, d_.data(), grad_d_.data(), nd);
    }
  }
  // The generator update: the instances (tau) drawn like the data's, z fresh.
  draw_batch(train_stream(iteration_, 252));
  backend_.generator_forward(model_.generator, g_.data(), z_.data(), tau_.data(), B, x_fake_.data());
  dx_.assign(std::size_t(B) * model_.x_dim, 0.f);
  if (adversarial) {
    score_.resize(std::size_t(B));
    backend_.critic_forward(model_.critic, d_.data(), x_fake_.data(), tau_.data(), B, score_.data(), dx_.data());
    double s = 0;
    for (float v : score_) s += v;
    log.gen_adversarial = float(-s / B);
    const float w = float(-config_.adversarial_weight / B);
    for (float& v : dx_) v *= w;
  }
  if (phi_) {
    sq_.resize(std::size_t(B));
    phi_grad_.resize(std::size_t(B) * model_.x_dim);
    phi_->evaluate(x_fake_.data(), inst_.data(), B, sq_.data(), phi_grad_.data());
    double s = 0;
    for (float v : sq_) s += v;
    log.gen_analytic = float(s / B);
    if (config_.beta > 0) {
      const float w = float(config_.beta / B);
      for (std::size_t i = 0; i < dx_.size(); ++i) dx_[i] += w * phi_grad_[i];
    }
  }
  log.gen_loss = float(config_.adversarial_weight * log.gen_adversarial + config_.beta * log.gen_analytic);
  backend_.generator_backward(model_.generator, g_.data(), dx_.data(), grad_g_.data());
  backend_.adam_step(config_.adam_generator, g_adam_, g_.data(), grad_g_.data(), ng);
  log.iteration = ++iteration_;
  return log;
}

void sample_generator(NnBackend& backend, const GanModel& model, const float* gparams, const float* tau, int n,
                      std::uint64_t seed, std::uint64_t stream, float* x, int chunk) {
  DGCS_CHECK(n >= 0 && chunk >= 1, "sample_generator: n >= 0 and chunk >= 1 needed");
  const std::int64_t tau_n = numel(model.tau_shape);
  PhiloxStream zs(seed, stream);
  std::vector<float> z, taus;
  for (int at = 0; at < n; at += chunk) {
    const int b = std::min(chunk, n - at);
    z.resize(std::size_t(b) * model.z_dim);
    for (float& v : z) v = float(zs.normal());
    taus.resize(std::size_t(b * tau_n));
    for (int k = 0; k < b; ++k) std::copy(tau, tau + tau_n, taus.begin() + std::int64_t(k) * tau_n);
    backend.generator_forward(model.generator, gparams, z.data(), taus.data(), b, x + std::int64_t(at) * model.x_dim);
  }
}

}  // namespace dgcs::nn
