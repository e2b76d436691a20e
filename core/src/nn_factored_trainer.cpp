// The factored model's training and ancestral sampling (dgcs/nn/factored_trainer.h): a sequence of
// backend ops per factor, no host arithmetic between them.
#include "dgcs/nn/factored_trainer.h"

#include <algorithm>

#include "dgcs/backend.h"
#include "dgcs/error.h"

namespace dgcs::nn {

// One factor's state, contexts and batch buffers. Row layout of its dataset (data.rows):
// [c(x_v) (cv) | c(x_Pa) (cp) | x (x_dim, raw)], one data row each.
struct FactoredTrainer::Factor {
  const FactorNet* net = nullptr;
  Stream stream;
  NetState g, d;
  DeviceDataset data;
  std::unique_ptr<NetContext> gctx, dctx;
  std::unique_ptr<Workspace> ws;
  int cv = 0, cp = 0, R = 0;
  Array<int> rows, inst;
  Array<float> batch, tau, z, gside, cfake, creal, cvtmp, eps, dout, gdside, dx, xfull, sq, gradfull;
  Array<float> xps, cps;  // the second phase: sampled parents (B x parent_dim) and their code (B x cp)
  Array<CriticLossValues> critic_values;
  Array<GeneratorLossValues> gen_values;
};

namespace {

// x[:, parents] packed into out (rows x parent_dim), on the backend.
void gather_parents(NnBackend& be, const FactorNet& f, const float* x, int x_stride, int rows, float* out, Stream st) {
  int at = 0;
  const int pd = f.parent_dim();
  for (std::size_t k = 0; k < f.parents.size(); ++k) {
    be.axpby_columns(rows, f.parent_sizes[k], 1.f, x + f.parent_offsets[k], x_stride, 0.f, out + at, pd, st);
    at += f.parent_sizes[k];
  }
}

// The second phase's rows: one stream for every factor, so that all factors draw the same rows
// (draw_rows' picks depend on the seed, the stream, k and data.n only, and every factor's dataset
// has the data's n rows); distinct from every factor's own stream base ((k + 1) 2^40).
constexpr std::uint64_t kChainRowsStream = std::uint64_t(0xFFFFFF) << 40;
constexpr int kChainRowsDraw = 252, kChainZDraw = 254;

}  // namespace

FactoredTrainer::FactoredTrainer(FactoredModel model, GanTrainConfig config, NnBackend& backend, const GanDataset& data,
                                 std::vector<const ProblemBatch*> phi, Replica replica)
    : model_(std::move(model)), config_(config), backend_(backend), phi_(std::move(phi)), replica_(replica) {
  setup(data);
  for (std::size_t k = 0; k < f_.size(); ++k) {
    Factor& f = *f_[k];
    std::vector<float> g(std::size_t(conditional_param_count(f.net->generator))), d(std::size_t(conditional_param_count(f.net->critic)));
    init_params(f.net->generator, config_.seed, kInitStreamGenerator + (std::uint64_t(k) << 20), g.data());
    init_params(f.net->critic, config_.seed, kInitStreamCritic + (std::uint64_t(k) << 20), d.data());
    f.g = make_net_state(backend_, g, f.stream);
    f.d = make_net_state(backend_, d, f.stream);
  }
}

FactoredTrainer::FactoredTrainer(const FactoredCheckpoint& c, NnBackend& backend, const GanDataset& data,
                                 std::vector<const ProblemBatch*> phi, Replica replica)
    : model_(c.model), config_(c.config), backend_(backend), phi_(std::move(phi)), replica_(replica) {
  DGCS_CHECK(c.has_training_state, "FactoredTrainer: the checkpoint holds no training state to resume from");
  const std::size_t nf = c.model.factors.size();
  DGCS_CHECK(c.generator.size() == nf && c.critic.size() == nf && c.generator_adam.size() == nf && c.critic_adam.size() == nf,
             "FactoredTrainer: the checkpoint's buffers do not fit its factors");
  setup(data);
  iteration_ = c.iteration;
  backend_.upload(it_.data(), &iteration_, sizeof iteration_, Stream{});
  for (std::size_t k = 0; k < nf; ++k) {
    Factor& f = *f_[k];
    DGCS_CHECK(std::int64_t(c.generator[k].size()) == conditional_param_count(f.net->generator) &&
                   std::int64_t(c.critic[k].size()) == conditional_param_count(f.net->critic),
               "FactoredTrainer: factor " + f.net->variable + "'s buffers do not fit its architecture");
    f.g = make_net_state(backend_, c.generator[k], c.generator_adam[k], f.stream);
    f.d = make_net_state(backend_, c.critic[k], c.critic_adam[k], f.stream);
  }
}

FactoredTrainer::~FactoredTrainer() = default;

void FactoredTrainer::setup(const GanDataset& data) {
  validate_factored_model(model_);
  validate_train_config(config_);
  const int X = model_.x_dim;
  DGCS_CHECK(data.x.rank() == 2 && data.x.dim(1) == X, "FactoredTrainer: the data's rows have " +
                                                           std::to_string(data.x.rank() == 2 ? data.x.dim(1) : 0) + " values, x_dim " +
                                                           std::to_string(X));
  DGCS_CHECK(data.size() >= 1 && std::int64_t(data.instance.size()) == data.size(), "FactoredTrainer: no data rows, or one instance per row missing");
  const std::int64_t tau_n = numel(model_.tau_shape);
  DGCS_CHECK(data.tau.size() == data.instances() * tau_n, "FactoredTrainer: tau does not have the model's shape " + shape_str(model_.tau_shape));
  for (int i : data.instance)
    DGCS_CHECK(i >= 0 && i < data.instances(), "FactoredTrainer: a row's instance " + std::to_string(i) + " is out of range");
  DGCS_CHECK(phi_.size() == model_.factors.size(),
             "FactoredTrainer: " + std::to_string(phi_.size()) + " analytic terms for " + std::to_string(model_.factors.size()) + " factors");
  for (std::size_t k = 0; k < phi_.size(); ++k) {
    const FactorNet& fn = model_.factors[k];
    DGCS_CHECK(phi_[k] != nullptr || fn.beta == 0.0, "FactoredTrainer: factor " + fn.variable + " has beta > 0 and no analytic term");
    DGCS_CHECK(!phi_[k] || (phi_[k]->num_variables() == X && phi_[k]->instances() == data.instances()),
               "FactoredTrainer: factor " + fn.variable + "'s analytic term does not fit the data (variables or instances)");
  }
  local_batch_ = local_batch(config_.batch, replica_);
  const int B = local_batch_;
  const Stream st;
  it_ = to_backend(backend_, &iteration_, 1, st);
  x_ = to_backend(backend_, data.x.data(), data.x.size(), st);
  const Array<int> instance = to_backend(backend_, data.instance, st);
  const int n = int(data.size());
  for (const FactorNet& fn : model_.factors) {
    auto f = std::make_unique<Factor>();
    f->net = &fn;
    f->cv = fn.code_dim();
    f->cp = fn.parent_code_dim();
    f->R = f->cv + f->cp + X;
    // the factor's dataset: [c(x_v) | c(x_Pa) | x] per row, tau[C_v] per instance
    DeviceDataset& d = f->data;
    d.n = n;
    d.instances = data.instances();
    d.row_dim = f->R;
    const Shape ts = fn.tau_shape(model_.tau_shape);
    d.tau_numel = numel(ts);
    std::vector<float> tv(std::size_t(d.instances * d.tau_numel));
    gather_tau_channels(data.tau.data(), d.instances, model_.tau_shape, fn.channels, tv.data());
    d.tau = to_backend(backend_, tv, st);
    d.instance = Array<int>(backend_, n);
    backend_.copy(d.instance.data(), instance.data(), sizeof(int) * std::size_t(n), st);
    d.rows = Array<float>(backend_, std::int64_t(n) * f->R);
    {
      Array<float> xv(backend_, std::int64_t(n) * fn.size), cvv(backend_, std::int64_t(n) * f->cv);
      backend_.axpby_columns(n, fn.size, 1.f, x_.data() + fn.offset, X, 0.f, xv.data(), fn.size, st);
      backend_.encode_rows(fn.x_input, fn.size, xv.data(), n, cvv.data(), st);
      backend_.axpby_columns(n, f->cv, 1.f, cvv.data(), f->cv, 0.f, d.rows.data(), f->R, st);
      if (f->cp > 0) {
        Array<float> xp(backend_, std::int64_t(n) * fn.parent_dim()), cpp(backend_, std::int64_t(n) * f->cp);
        gather_parents(backend_, fn, x_.data(), X, n, xp.data(), st);
        backend_.encode_rows(fn.parent_input, fn.parent_dim(), xp.data(), n, cpp.data(), st);
        backend_.axpby_columns(n, f->cp, 1.f, cpp.data(), f->cp, 0.f, d.rows.data() + f->cv, f->R, st);
        backend_.synchronize(st);
      }
      backend_.axpby_columns(n, X, 1.f, x_.data(), X, 0.f, d.rows.data() + f->cv + f->cp, f->R, st);
      backend_.synchronize(st);
    }
    f->gctx = backend_.make_context(fn.generator, B);
    f->dctx = backend_.make_context(fn.critic, B);
    f->ws = backend_.make_workspace();
    f->rows = Array<int>(backend_, B);
    f->inst = Array<int>(backend_, B);
    f->batch = Array<float>(backend_, std::int64_t(B) * f->R);
    f->tau = Array<float>(backend_, std::int64_t(B) * d.tau_numel);
    f->z = Array<float>(backend_, std::int64_t(B) * fn.z_dim);
    f->gside = Array<float>(backend_, std::int64_t(B) * (fn.z_dim + f->cp));
    f->cfake = Array<float>(backend_, std::int64_t(B) * (f->cv + f->cp));
    f->creal = Array<float>(backend_, std::int64_t(B) * (f->cv + f->cp));
    f->cvtmp = Array<float>(backend_, std::int64_t(B) * f->cv);
    f->eps = Array<float>(backend_, B);
    // dL/dD per row of the generator's adversarial term: -w / B
    f->dout = to_backend(backend_, std::vector<float>(std::size_t(B), float(-config_.adversarial_weight / B)), st);
    f->gdside = Array<float>(backend_, std::int64_t(B) * (f->cv + f->cp));
    f->dx = Array<float>(backend_, std::int64_t(B) * fn.size);
    f->xfull = Array<float>(backend_, std::int64_t(B) * X);
    f->sq = Array<float>(backend_, B);
    f->gradfull = Array<float>(backend_, std::int64_t(B) * X);
    f->xps = Array<float>(backend_, std::int64_t(B) * std::max(1, fn.parent_dim()));
    f->cps = Array<float>(backend_, std::int64_t(B) * std::max(1, f->cp));
    f->critic_values = zeros<CriticLossValues>(backend_, 1, st);
    f->gen_values = zeros<GeneratorLossValues>(backend_, 1, st);
    f_.push_back(std::move(f));
  }
  xs_ = Array<float>(backend_, std::int64_t(B) * X);
}

bool FactoredTrainer::sampled_phase() const {
  return config_.sampled_parents_from > 0 && iteration_ + 1 >= config_.sampled_parents_from;
}

// The second phase's chain: on the step's common rows (kChainRowsStream), every factor in the
// graph's order draws x_v = G_v(z, c(x_Pa)) with x_Pa the values drawn before it in this pass
// (factor 0's: the data rows' x), into xs_ (B x x_dim). Parameters as at the start of the step.
void FactoredTrainer::sample_parents_chain() {
  const int B = local_batch_, X = model_.x_dim;
  const std::int64_t first = std::int64_t(replica_.rank()) * B;
  for (std::size_t k = 0; k < f_.size(); ++k) {
    Factor& f = *f_[k];
    const FactorNet& fn = *f.net;
    const Stream st = f.stream;
    const int gs = fn.z_dim + f.cp;
    backend_.draw_rows(f.data, config_.seed, DrawStream{kChainRowsStream, it_.data()}, kChainRowsDraw, first, B, f.rows.data(),
                       f.inst.data(), f.batch.data(), f.tau.data(), st);
    if (k == 0) backend_.axpby_columns(B, X, 1.f, f.batch.data() + f.cv + f.cp, f.R, 0.f, xs_.data(), X, st);
    backend_.draw_normal(config_.seed, DrawStream{factor_stream_base(k), it_.data()}, kChainZDraw, first * fn.z_dim, f.z.size(),
                         f.z.data(), st);
    backend_.axpby_columns(B, fn.z_dim, 1.f, f.z.data(), fn.z_dim, 0.f, f.gside.data(), gs, st);
    if (f.cp > 0) {
      gather_parents(backend_, fn, xs_.data(), X, B, f.xps.data(), st);
      backend_.encode_rows(fn.parent_input, fn.parent_dim(), f.xps.data(), B, f.cps.data(), st);
      backend_.axpby_columns(B, f.cp, 1.f, f.cps.data(), f.cp, 0.f, f.gside.data() + fn.z_dim, gs, st);
    }
    backend_.forward(fn.generator, f.g.params.data(), f.gside.data(), f.tau.data(), B, *f.gctx, *f.ws, st);
    backend_.axpby_columns(B, fn.size, 1.f, f.gctx->output(), fn.size, 0.f, xs_.data() + fn.offset, X, st);
    backend_.synchronize(st);  // the next factor reads xs_ on its own stream
  }
  // every factor's sampled parents, in code form, for its generator update
  for (auto& fp : f_) {
    Factor& f = *fp;
    if (f.cp == 0) continue;
    gather_parents(backend_, *f.net, xs_.data(), X, B, f.xps.data(), f.stream);
    backend_.encode_rows(f.net->parent_input, f.net->parent_dim(), f.xps.data(), B, f.cps.data(), f.stream);
    backend_.synchronize(f.stream);
  }
}

// Draws of factor k at step i: PhiloxStream(seed, factor_stream_base(k) + 256 i + j), j as in
// the joint trainer (4c, 4c + 1, 4c + 2 for critic update c; 252, 253 for the generator's).
void FactoredTrainer::enqueue_factor(std::size_t k) {
  Factor& f = *f_[k];
  const FactorNet& fn = *f.net;
  const int B = local_batch_, cs = f.cv + f.cp;
  const DrawStream at{factor_stream_base(k), it_.data()};
  const Stream st = f.stream;
  GradientReducer* reduce = replica_.reducer;  // a data-parallel replica averages (data_parallel.h)
  if (config_.adversarial_weight > 0) {
    for (int j = 0; j < config_.critic_steps; ++j) {
      generate(k, 4 * j, 4 * j + 1);
      backend_.axpby_columns(B, cs, 1.f, f.batch.data(), f.R, 0.f, f.creal.data(), cs, st);
      backend_.draw_uniform(config_.seed, at, 4 * j + 2, std::int64_t(replica_.rank()) * B, B, f.eps.data(), st);
      backend_.critic_loss_grad(fn.critic, f.d, f.creal.data(), f.cfake.data(), f.eps.data(), f.tau.data(), B, float(config_.lambda_gp),
                                f.critic_values.data(), *f.ws, st);
      if (reduce) reduce->mean(f.d.grads.data(), f.d.grads.size(), st);
      backend_.adam_step(config_.adam_critic, f.d, st);
    }
    if (reduce) reduce->mean(reinterpret_cast<float*>(f.critic_values.data()), 5, st);
  }
  generator_grad(k);
  if (reduce) {
    reduce->mean(f.g.grads.data(), f.g.grads.size(), st);
    reduce->mean(reinterpret_cast<float*>(f.gen_values.data()), 3, st);
  }
  backend_.adam_step(config_.adam_generator, f.g, st);
}

// Factor k's batch (draws jr, jz of the current iteration), its generator side [z | c(x_Pa) of the
// batch's rows], G_v's forward pass and the fake critic input [c(G_v) | c(x_Pa)].
// sampled: the second phase's generator update: the chain's rows, the parents' code from
// sample_parents_chain (f.cps) instead of the data's.
void FactoredTrainer::generate(std::size_t k, int jr, int jz, bool sampled) {
  Factor& f = *f_[k];
  const FactorNet& fn = *f.net;
  const int B = local_batch_, cs = f.cv + f.cp, gs = fn.z_dim + f.cp;
  const std::int64_t first = std::int64_t(replica_.rank()) * B;  // this replica's slice of the batch
  const DrawStream at{factor_stream_base(k), it_.data()};
  const Stream st = f.stream;
  if (sampled)
    backend_.draw_rows(f.data, config_.seed, DrawStream{kChainRowsStream, it_.data()}, kChainRowsDraw, first, B, f.rows.data(),
                       f.inst.data(), f.batch.data(), f.tau.data(), st);
  else
    backend_.draw_rows(f.data, config_.seed, at, jr, first, B, f.rows.data(), f.inst.data(), f.batch.data(), f.tau.data(), st);
  backend_.draw_normal(config_.seed, at, jz, first * fn.z_dim, f.z.size(), f.z.data(), st);
  backend_.axpby_columns(B, fn.z_dim, 1.f, f.z.data(), fn.z_dim, 0.f, f.gside.data(), gs, st);
  const float* parent_code = sampled ? f.cps.data() : f.batch.data() + f.cv;
  const int parent_stride = sampled ? f.cp : f.R;
  if (f.cp > 0) backend_.axpby_columns(B, f.cp, 1.f, parent_code, parent_stride, 0.f, f.gside.data() + fn.z_dim, gs, st);
  backend_.forward(fn.generator, f.g.params.data(), f.gside.data(), f.tau.data(), B, *f.gctx, *f.ws, st);
  // the fake critic input [c(G) | c(x_Pa)]
  backend_.encode_rows(fn.x_input, fn.size, f.gctx->output(), B, f.cvtmp.data(), st);
  backend_.axpby_columns(B, f.cv, 1.f, f.cvtmp.data(), f.cv, 0.f, f.cfake.data(), cs, st);
  if (f.cp > 0) backend_.axpby_columns(B, f.cp, 1.f, parent_code, parent_stride, 0.f, f.cfake.data() + f.cv, cs, st);
}

// The generator update's loss gradient of factor k into its gradient buffer (no update).
void FactoredTrainer::generator_grad(std::size_t k) {
  Factor& f = *f_[k];
  const FactorNet& fn = *f.net;
  const int B = local_batch_, X = model_.x_dim, cs = f.cv + f.cp;
  const Stream st = f.stream;
  const bool sampled = sampled_phase();
  generate(k, 252, 253, sampled);
  GeneratorLossValues* gv = f.gen_values.data();
  if (config_.adversarial_weight > 0) {
    backend_.forward(fn.critic, f.d.params.data(), f.cfake.data(), f.tau.data(), B, *f.dctx, *f.ws, st);
    backend_.mean_column(B, f.dctx->output(), 1, -1.f, &gv->adversarial, st);
    backend_.backward(fn.critic, f.d.params.data(), f.dout.data(), *f.dctx, nullptr, f.gdside.data(), *f.ws, st);
    backend_.axpby_columns(B, f.cv, 1.f, f.gdside.data(), cs, 0.f, f.cvtmp.data(), f.cv, st);
    backend_.encode_rows_backward(fn.x_input, fn.size, f.gctx->output(), B, f.cvtmp.data(), f.dx.data(), st);
  } else {
    backend_.zero(f.dx.data(), sizeof(float) * std::size_t(f.dx.size()), st);
    backend_.zero(&gv->adversarial, sizeof(float), st);
  }
  if (phi_[k] && fn.beta > 0) {
    // x of the batch's rows with x_v replaced by G_v's: phi_v sees v and its parents (the second
    // phase: the chain's x, its parents sampled)
    if (sampled)
      backend_.copy(f.xfull.data(), xs_.data(), sizeof(float) * std::size_t(B) * std::size_t(X), st);
    else
      backend_.axpby_columns(B, X, 1.f, f.batch.data() + cs, f.R, 0.f, f.xfull.data(), X, st);
    backend_.axpby_columns(B, fn.size, 1.f, f.gctx->output(), fn.size, 0.f, f.xfull.data() + fn.offset, X, st);
    backend_.synchronize(st);
    phi_[k]->violation_sq(f.xfull.data(), f.inst.data(), B, f.sq.data(), f.gradfull.data(), st.handle);
    backend_.mean_column(B, f.sq.data(), 1, 1.f, &gv->analytic, st);
    backend_.axpby_columns(B, fn.size, float(fn.beta / B), f.gradfull.data() + fn.offset, X, 1.f, f.dx.data(), fn.size, st);
  } else {
    backend_.zero(&gv->analytic, sizeof(float), st);
  }
  backend_.backward(fn.generator, f.g.params.data(), f.dx.data(), *f.gctx, f.g.grads.data(), nullptr, *f.ws, st);
}

float FactoredTrainer::generator_loss_grad(std::size_t k) {
  DGCS_CHECK(k < f_.size(), "generator_loss_grad: no factor " + std::to_string(k));
  if (sampled_phase()) sample_parents_chain();
  generator_grad(k);
  const GeneratorLossValues v = to_host(f_[k]->gen_values, f_[k]->stream).at(0);
  return float(config_.adversarial_weight * v.adversarial + f_[k]->net->beta * v.analytic);
}
std::vector<float> FactoredTrainer::generator_grads(std::size_t k) const { return to_host(f_.at(k)->g.grads, f_.at(k)->stream); }
std::vector<float> FactoredTrainer::generator_params_host(std::size_t k) const { return params_to_host(f_.at(k)->g, f_.at(k)->stream); }
void FactoredTrainer::set_generator_params(std::size_t k, const std::vector<float>& p) {
  DGCS_CHECK(k < f_.size() && std::int64_t(p.size()) == f_[k]->g.size(), "set_generator_params: a buffer of the wrong size");
  backend_.upload(f_[k]->g.params.data(), p.data(), sizeof(float) * p.size(), f_[k]->stream);
}

void FactoredTrainer::enqueue_step() {
  if (sampled_phase()) sample_parents_chain();  // before any update: the parents at the step's start
  for (std::size_t k = 0; k < f_.size(); ++k) enqueue_factor(k);
  for (auto& f : f_) backend_.synchronize(f->stream);
  backend_.advance(it_.data(), Stream{});
  ++iteration_;
}

FactoredStepLog FactoredTrainer::last_log() {
  FactoredStepLog log;
  log.iteration = iteration_;
  for (auto& f : f_) {
    FactorStepLog l;
    l.generator = to_host(f->gen_values, f->stream).at(0);
    l.generator.loss = float(config_.adversarial_weight * l.generator.adversarial + f->net->beta * l.generator.analytic);
    if (config_.adversarial_weight > 0) l.critic = to_host(f->critic_values, f->stream).at(0);
    log.critic_loss += l.critic.loss;
    log.gen_adversarial += l.generator.adversarial;
    log.gen_analytic += l.generator.analytic;
    log.gen_loss += l.generator.loss;
    log.factors.push_back(l);
  }
  return log;
}

FactoredStepLog FactoredTrainer::step() {
  enqueue_step();
  return last_log();
}

std::vector<const float*> FactoredTrainer::generator_params() const {
  std::vector<const float*> p;
  for (const auto& f : f_) p.push_back(f->g.params.data());
  return p;
}

FactoredCheckpoint FactoredTrainer::checkpoint(const std::string& task, const std::vector<VariableInfo>& variables) const {
  FactoredCheckpoint c;
  c.model = model_;
  c.task = task;
  c.variables = variables;
  c.config = config_;
  c.has_training_state = true;
  c.iteration = iteration_;
  for (const auto& f : f_) {
    c.generator.push_back(params_to_host(f->g, f->stream));
    c.critic.push_back(params_to_host(f->d, f->stream));
    c.generator_adam.push_back(adam_to_host(f->g, f->stream));
    c.critic_adam.push_back(adam_to_host(f->d, f->stream));
  }
  return c;
}

void sample_factored(NnBackend& be, const FactoredModel& model, const std::vector<const float*>& gparams, const float* tau, int n,
                     std::uint64_t seed, std::uint64_t stream, float* x, int chunk, std::int64_t first_row) {
  DGCS_CHECK(n >= 0 && chunk >= 1 && first_row >= 0, "sample_factored: n >= 0, chunk >= 1 and first_row >= 0 needed");
  DGCS_CHECK(gparams.size() == model.factors.size(), "sample_factored: one parameter buffer per factor needed");
  if (n == 0) return;
  const Stream st;
  const int X = model.x_dim, rows = std::min(chunk, n);
  std::unique_ptr<Workspace> ws = be.make_workspace();
  struct Per {
    Array<float> tau, z, xp, cp, side;
    std::unique_ptr<NetContext> full;
  };
  std::vector<Per> per(model.factors.size());
  for (std::size_t k = 0; k < model.factors.size(); ++k) {
    const FactorNet& f = model.factors[k];
    Per& p = per[k];
    const Shape ts = f.tau_shape(model.tau_shape);
    std::vector<float> tv(std::size_t(numel(ts)));
    gather_tau_channels(tau, 1, model.tau_shape, f.channels, tv.data());
    p.tau = to_backend(be, tv, st);
    p.z = Array<float>(be, std::int64_t(rows) * f.z_dim);
    p.xp = Array<float>(be, std::int64_t(rows) * std::max(1, f.parent_dim()));
    p.cp = Array<float>(be, std::int64_t(rows) * std::max(1, f.parent_code_dim()));
    p.side = Array<float>(be, std::int64_t(rows) * (f.z_dim + f.parent_code_dim()));
    p.full = be.make_context(f.generator, rows);
  }
  Array<float> xb(be, std::int64_t(rows) * X);
  for (int at = 0; at < n; at += chunk) {
    const int b = std::min(chunk, n - at);
    for (std::size_t k = 0; k < model.factors.size(); ++k) {
      const FactorNet& f = model.factors[k];
      Per& p = per[k];
      std::unique_ptr<NetContext> tail;
      NetContext* ctx = p.full.get();
      if (b != rows) {
        tail = be.make_context(f.generator, b);
        ctx = tail.get();
      }
      const int cp = f.parent_code_dim(), gs = f.z_dim + cp;
      be.draw_normal(seed, DrawStream{stream + (std::uint64_t(k) << 48), nullptr}, 0, (first_row + at) * f.z_dim,
                     std::int64_t(b) * f.z_dim, p.z.data(), st);
      be.axpby_columns(b, f.z_dim, 1.f, p.z.data(), f.z_dim, 0.f, p.side.data(), gs, st);
      if (cp > 0) {  // the parents sampled before, in their critic input form
        gather_parents(be, f, xb.data(), X, b, p.xp.data(), st);
        be.encode_rows(f.parent_input, f.parent_dim(), p.xp.data(), b, p.cp.data(), st);
        be.axpby_columns(b, cp, 1.f, p.cp.data(), cp, 0.f, p.side.data() + f.z_dim, gs, st);
      }
      be.forward(f.generator, gparams[k], p.side.data(), p.tau.data(), 1, *ctx, *ws, st);
      be.axpby_columns(b, f.size, 1.f, ctx->output(), f.size, 0.f, xb.data() + f.offset, X, st);
      be.synchronize(st);
    }
    be.download(x + std::int64_t(at) * X, xb.data(), sizeof(float) * std::size_t(b) * std::size_t(X), st);
  }
}

void sample_factor(NnBackend& be, const FactoredModel& model, std::size_t k, const float* gparams, const float* tau,
                   const float* parents, int n, std::uint64_t seed, std::uint64_t stream, float* x_v) {
  DGCS_CHECK(k < model.factors.size() && n >= 1, "sample_factor: no factor " + std::to_string(k) + ", or n < 1");
  const FactorNet& f = model.factors[k];
  const Stream st;
  const int cp = f.parent_code_dim(), gs = f.z_dim + cp;
  std::vector<float> tv(std::size_t(numel(f.tau_shape(model.tau_shape))));
  gather_tau_channels(tau, 1, model.tau_shape, f.channels, tv.data());
  const Array<float> tau_b = to_backend(be, tv, st);
  Array<float> z(be, std::int64_t(n) * f.z_dim), side(be, std::int64_t(n) * gs);
  be.draw_normal(seed, DrawStream{stream, nullptr}, 0, 0, z.size(), z.data(), st);
  be.axpby_columns(n, f.z_dim, 1.f, z.data(), f.z_dim, 0.f, side.data(), gs, st);
  if (cp > 0) {
    DGCS_CHECK(parents != nullptr, "sample_factor: factor " + f.variable + " has parents; their values are needed");
    const Array<float> xp = to_backend(be, parents, std::int64_t(n) * f.parent_dim(), st);
    Array<float> c(be, std::int64_t(n) * cp);
    be.encode_rows(f.parent_input, f.parent_dim(), xp.data(), n, c.data(), st);
    be.axpby_columns(n, cp, 1.f, c.data(), cp, 0.f, side.data() + f.z_dim, gs, st);
    be.synchronize(st);
  }
  std::unique_ptr<Workspace> ws = be.make_workspace();
  std::unique_ptr<NetContext> ctx = be.make_context(f.generator, n);
  be.forward(f.generator, gparams, side.data(), tau_b.data(), 1, *ctx, *ws, st);
  be.download(x_v, ctx->output(), sizeof(float) * std::size_t(n) * std::size_t(f.size), st);
}

HeldOutMetric evaluate_held_out(NnBackend& backend, const FactoredModel& model, const std::vector<const float*>& gparams,
                                const HeldOutSet& set, int seeds_per_scene, std::uint64_t seed) {
  const std::int64_t tau_n = numel(model.tau_shape);
  DGCS_CHECK(set.tau.size() == set.scenes() * tau_n, "evaluate_held_out: tau does not hold one image per scene of shape " +
                                                         shape_str(model.tau_shape));
  return held_out_metric(set, seeds_per_scene, model.x_dim, [&](std::int64_t s, float* x) {
    sample_factored(backend, model, gparams, set.tau.data() + s * tau_n, seeds_per_scene, seed, kHeldOutStream + std::uint64_t(s), x);
  });
}

}  // namespace dgcs::nn
