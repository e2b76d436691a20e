#include "train_factored.h"

#include "train_replicas.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
#include <sstream>

#include "cli.h"
#include "train_log.h"
#include "dgcs/cpu/cpu_backend.h"
#include "dgcs/cpu/nn_backend.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/nn/factored_checkpoint.h"
#include "dgcs/nn/factored_trainer.h"
#include "dgcs/scenes/factor_channels.h"

namespace dgcs::cli {

namespace fs = std::filesystem;

std::map<std::string, double> parse_betas(const std::string& text) {
  std::map<std::string, double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0) throw UsageError{"--betas: expected v=b entries separated by commas, got '" + item + "'"};
    const double b = parse_double(item.substr(eq + 1), "--betas " + item.substr(0, eq));
    if (!(b >= 0) || !std::isfinite(b)) throw UsageError{"--betas: beta of " + item.substr(0, eq) + " must be finite and >= 0"};
    if (!out.emplace(item.substr(0, eq), b).second) throw UsageError{"--betas: " + item.substr(0, eq) + " appears twice"};
  }
  return out;
}

namespace {

// The factored step's losses, summed over the factors, in the joint log's columns.
nn::GanStepLog as_row(const nn::FactoredStepLog& f) {
  nn::GanStepLog l;
  l.iteration = f.iteration;
  for (const nn::FactorStepLog& x : f.factors) {
    l.critic.loss += x.critic.loss, l.critic.d_real += x.critic.d_real, l.critic.d_fake += x.critic.d_fake;
    l.critic.gp += x.critic.gp, l.critic.grad_norm += x.critic.grad_norm;
  }
  l.gen_adversarial = float(f.gen_adversarial);
  l.gen_analytic = float(f.gen_analytic);
  l.gen_loss = float(f.gen_loss);
  return l;
}

}  // namespace

int run_train_factored(const FactoredTrainInputs& in) {
  const Problem& P = *in.problems.at(0);
  std::set<std::string> names;
  for (const VariableInfo& v : P.variables()) names.insert(v.name);
  for (const auto& kv : in.betas)
    if (!names.count(kv.first)) throw UsageError{"--betas: '" + kv.first + "' is not a variable of " + in.task};
  nn::FactoredModelConfig mc;
  mc.z_dim = in.sizes.z_dim;
  mc.encoder_channels = in.sizes.encoder_channels;
  mc.encoder_kernel = in.sizes.encoder_kernel;
  mc.feature_dim = in.sizes.feature_dim;
  mc.generator_hidden = in.sizes.generator_hidden;
  mc.critic_hidden = in.sizes.critic_hidden;
  mc.slope = in.sizes.slope;
  mc.tau_shape = in.sizes.tau_shape;
  const std::string task = in.task;
  const nn::FactoredModel model = nn::make_factored_model(
      P.variables(), in.order, P.lower(), P.upper(), in.data->x.data(), in.data->size(), mc,
      [&](const std::string& v) { return factor_tau_channels(task, v); },
      [&](const std::string& v) { return in.betas.count(v) ? in.betas.at(v) : in.config.beta; });

  // one analytic term per factor: the blocks whose last-sampled variable is v
  // (each replica prepares its own, on its device)
  auto prepare_phis = [&](Backend& cb, std::vector<std::unique_ptr<ProblemBatch>>& phis) {
    std::vector<const ProblemBatch*> phi;
    for (const nn::FactorNet& f : model.factors) {
      BatchOptions o;
      o.unit_scales = in.config.unit_row_scales;
      o.block_weight = nn::factor_block_weight(P.variables(), in.order, f.variable);
      if (in.config.bound_weight > 0) {  // v's own bounds (its parents' are their factors')
        o.bound_weights.assign(P.variables().size(), 0.0);
        for (size_t k = 0; k < P.variables().size(); ++k)
          if (P.variables()[k].name == f.variable) o.bound_weights[k] = in.config.bound_weight;
      }
      phis.push_back(cb.prepare(in.problems, o));
      phi.push_back(phis.back().get());
    }
    return phi;
  };
  const std::unique_ptr<Backend> constraint_backend = make_constraint_backend(in.device, in.threads);
  std::vector<std::unique_ptr<ProblemBatch>> phis;
  const std::vector<const ProblemBatch*> phi = prepare_phis(*constraint_backend, phis);

  TrainReplicas replicas(in.device, in.world);
  const std::unique_ptr<nn::NnBackend> backend_ptr = make_nn_backend(in.device);
  nn::NnBackend& backend = *backend_ptr;
  std::unique_ptr<nn::FactoredTrainer> trainer;
  std::string csv = kCsvHeader;
  nn::FactoredCheckpoint ck;
  const bool resuming = fs::exists(in.out);
  auto make_trainer = [&](nn::NnBackend& be, const std::vector<const ProblemBatch*>& phi_r, nn::Replica replica) {
    return resuming ? std::make_unique<nn::FactoredTrainer>(ck, be, *in.data, phi_r, replica)
                    : std::make_unique<nn::FactoredTrainer>(model, in.config, be, *in.data, phi_r, replica);
  };
  if (resuming) {
    try {
      ck = nn::load_factored_checkpoint(in.out);
    } catch (const Error& e) {
      throw Error("--out '" + in.out + "' exists and is not a factored dgcs checkpoint to resume (" + e.what() +
                  "); remove it or choose another --out");
    }
    nn::check_factored_checkpoint_matches(ck, P.task(), P.variables(), in.order);
    if (!ck.has_training_state) throw Error(in.out + ": a model without training state; cannot resume (choose another --out)");
    if (nn::factored_model_to_json(ck.model) != nn::factored_model_to_json(model))
      throw Error(in.out + ": holds a run of another architecture (size options, betas or dataset statistics differ); cannot resume");
    if (nn::train_config_to_json(ck.config) != nn::train_config_to_json(in.config))
      throw Error(in.out + ": holds a run of other training settings (" + nn::train_config_to_json(ck.config) + "); cannot resume");
    if (ck.iteration > in.steps)
      throw Error(in.out + ": already at step " + std::to_string(ck.iteration) + ", beyond --steps " + std::to_string(in.steps));
    trainer = make_trainer(backend, phi, replicas.replica(0, backend));
    if (in.log && fs::exists(*in.log)) {
      std::istringstream s(read_file(*in.log));
      std::string line;
      std::getline(s, line);
      while (std::getline(s, line)) {
        char* end = nullptr;
        const long long st = std::strtoll(line.c_str(), &end, 10);
        if (line.empty() || end == line.c_str() || *end != ',') throw Error(*in.log + ": not a dgcs train log (a row without a step)");
        if (st <= ck.iteration) csv += line + "\n";
      }
    }
    std::fprintf(stderr, "dgcs train: resuming %s at step %lld of %lld\n", in.out.c_str(), (long long)ck.iteration, in.steps);
  } else {
    trainer = make_trainer(backend, phi, replicas.replica(0, backend));
  }
  std::int64_t ng = 0, nd = 0;
  for (const nn::FactorNet& f : model.factors) ng += nn::conditional_param_count(f.generator), nd += nn::conditional_param_count(f.critic);
  const std::string gpu_name = device_description(in.device);
  const std::string device_text = std::string(device_name(in.device)) + (gpu_name.empty() ? "" : " (" + gpu_name + ")");
  std::fprintf(stderr, "dgcs train: %s, %lld solutions from %s, factored model (%zu factors, %lld + %lld parameters), batch %d, %s, %d thread(s)\n",
               in.task.c_str(), (long long)in.data->size(), in.data_dir.c_str(), model.factors.size(), (long long)ng, (long long)nd,
               in.config.batch, device_text.c_str(), in.threads);
  for (const nn::FactorNet& f : model.factors) {
    std::string pa, ch;
    for (const std::string& p : f.parents) pa += (pa.empty() ? "" : ",") + p;
    for (int c : f.channels) ch += (ch.empty() ? "" : ",") + std::to_string(c);
    std::fprintf(stderr, "  factor %-5s | %-24s channels %-8s beta %g\n", f.variable.c_str(), pa.empty() ? "-" : pa.c_str(), ch.c_str(), f.beta);
  }
  if (in.config.sampled_parents_from > 0)
    std::fprintf(stderr, "dgcs train: second phase from update %lld: parents drawn by the upstream generators\n",
                 (long long)in.config.sampled_parents_from);
  if (in.world > 1)
    std::fprintf(stderr, "dgcs train: data parallel: %s, %d rows each\n", replicas.describe().c_str(), in.config.batch / in.world);
  const bool evaluating = in.eval_every > 0 && in.held->scenes() > 0;
  auto evaluate = [&]() {
    return nn::evaluate_held_out(backend, model, trainer->generator_params(), *in.held, int(in.eval_seeds), in.config.seed);
  };
  auto print_eval = [&](long long step, const nn::HeldOutMetric& h) {
    std::fprintf(stderr, "step %lld/%lld  held out: mean ||phi||^2 %.4g, median max violation %.4g, unprojected feasible %.3g\n", step,
                 in.steps, h.mean_sq, h.median_max_violation, h.feasible_fraction);
  };
  if (evaluating) std::fprintf(stderr, "dgcs train: held-out metric every %lld steps on %s\n", in.eval_every, in.held_from.c_str());
  if (evaluating && trainer->iteration() == 0) {
    const nn::HeldOutMetric h = evaluate();
    csv += csv_row(0, nullptr, &h);
    print_eval(0, h);
  }
  auto save = [&]() {
    if (in.log) write_file_atomic(*in.log, csv);
    if (in.plot) plot_losses(*in.plot, csv);
    nn::save_factored_checkpoint(in.out, trainer->checkpoint(P.task(), P.variables()));
  };
  auto finite = [](const nn::FactoredStepLog& f) {
    for (const nn::FactorStepLog& x : f.factors)
      if (!std::isfinite(x.critic.loss) || !std::isfinite(x.generator.loss)) return false;
    return true;
  };
  // ranks 1 .. N-1: their own backend, analytic terms and trainer; the same steps as rank 0 below
  // (the factored step is not captured; its enqueue synchronizes inside, so it is not guarded:
  // each rank checks for an abort before each step)
  try {
  replicas.start([&](int rank) {
    const std::unique_ptr<Backend> cb = make_constraint_backend(in.device, in.threads);
    std::vector<std::unique_ptr<ProblemBatch>> own;
    const std::vector<const ProblemBatch*> phi_r = prepare_phis(*cb, own);
    const std::unique_ptr<nn::NnBackend> be = make_nn_backend(in.device);
    const std::unique_ptr<nn::FactoredTrainer> t = make_trainer(*be, phi_r, replicas.replica(rank, *be));
    while (t->iteration() < in.steps) {
      replicas.check();
      if (!finite(t->step())) throw Error("replica " + std::to_string(rank) + ": a factor's loss is not finite");
    }
  });
  while (trainer->iteration() < in.steps) {
    replicas.check();
    const nn::FactoredStepLog f = trainer->step();
    const nn::GanStepLog l = as_row(f);
    const bool eval_now = evaluating && l.iteration % in.eval_every == 0;
    nn::HeldOutMetric h;
    if (eval_now) h = evaluate();
    csv += csv_row(l.iteration, &l, eval_now ? &h : nullptr);
    for (std::size_t k = 0; k < f.factors.size(); ++k)
      if (!std::isfinite(f.factors[k].critic.loss) || !std::isfinite(f.factors[k].generator.loss))
        throw Error("step " + std::to_string(l.iteration) + ": factor " + model.factors[k].variable + "'s loss is not finite; " + in.out +
                    " and the log hold the last save; try a smaller beta");
    if (l.iteration % in.print_every == 0 || l.iteration == in.steps) {
      std::fprintf(stderr, "step %lld/%lld  critic %.4g (gp %.4g)  gen %.4g (adv %.4g, analytic %.4g), sums over %zu factors\n",
                   (long long)l.iteration, in.steps, l.critic.loss, l.critic.gp, l.gen_loss, l.gen_adversarial, l.gen_analytic,
                   f.factors.size());
      // each factor's own terms (the CSV holds the sums): which factor holds a residual
      std::string per = "  per factor (critic, d_real, adv, analytic ||phi_v||^2):";
      for (std::size_t k = 0; k < f.factors.size(); ++k) {
        char c[160];
        const nn::FactorStepLog& x = f.factors[k];
        std::snprintf(c, sizeof c, "%s %s %.4g, %.4g, %.4g, %.4g", k ? ";" : "", model.factors[k].variable.c_str(), x.critic.loss,
                      x.critic.d_real, x.generator.adversarial, x.generator.analytic);
        per += c;
      }
      std::fprintf(stderr, "%s\n", per.c_str());
    }
    if (eval_now) print_eval(l.iteration, h);
    if (l.iteration % in.save_every == 0 && l.iteration != in.steps) save();
  }
  } catch (...) {
    replicas.fail_and_rethrow(std::current_exception());  // the other replicas may wait for this one
  }
  replicas.join();
  save();
  std::fprintf(stderr, "dgcs train: wrote %s\n", in.out.c_str());
  return 0;
}

}  // namespace dgcs::cli
