#include "dgcs/dataset/evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <set>

#include <nlohmann/json.hpp>

#include "dgcs/error.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/projection/batched.h"
#include "dgcs/projection/pool.h"

namespace dgcs {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Running means that skip NaN.
struct Mean {
  double sum = 0;
  int n = 0;
  void add(double v) {
    if (std::isfinite(v)) sum += v, ++n;
  }
  double get() const { return n ? sum / n : kNaN; }
};
}  // namespace

EvaluationTable evaluate_seeder(const TaskSpec& task, const SplitData& test, const Seeder& seeder, const EvaluationOptions& o) {
  DGCS_CHECK(o.samples >= 1 && o.test_instances >= 1, "evaluate_seeder: samples and test_instances must be >= 1");
  require_cpu_projector(o.projector);
  EvaluationTable table;
  table.task = task.name();
  const int threads = o.workers > 0 ? o.workers : 0;  // the metrics' threads: as many as the projection's
  const std::int64_t tau_n = std::int64_t(test.tau.size()) / std::max<std::int64_t>(1, test.instances());
  // the references of every instance, in the split's row order
  std::vector<std::vector<double>> refs(std::size_t(test.instances()));
  for (std::int64_t r = 0; r < test.rows(); ++r) {
    auto& v = refs[std::size_t(test.instance[std::size_t(r)])];
    v.insert(v.end(), test.x.begin() + r * test.x_dim, test.x.begin() + (r + 1) * test.x_dim);
  }
  std::vector<std::unique_ptr<Problem>> problems;
  std::vector<int> chosen;
  for (std::int64_t i = 0; i < test.instances() && int(chosen.size()) < o.test_instances; ++i) {
    if (refs[std::size_t(i)].empty()) continue;
    chosen.push_back(int(i));
    problems.push_back(task.make_problem(test.scenes[std::size_t(i)]));
  }
  if (chosen.empty()) throw Error("evaluate: the test split holds no instance with a stored solution (the reference set)");

  // seeds, and the pool's inputs for all instances at once
  std::vector<std::vector<double>> seeds;
  std::vector<int> problem_of;
  std::vector<const Problem*> pp;
  for (std::size_t k = 0; k < chosen.size(); ++k) {
    const int i = chosen[k];
    const Problem& P = *problems[k];
    pp.push_back(&P);
    const int dim = P.num_variables();
    DGCS_CHECK(dim == test.x_dim, "evaluate: the problem has " + std::to_string(dim) + " variables, the dataset's rows " +
                                      std::to_string(test.x_dim));
    std::vector<double> x;
    seeder(P, test.tau.data() + std::int64_t(i) * tau_n, o.samples, std::uint64_t(i), x);
    if (x.size() != std::size_t(o.samples) * std::size_t(dim))
      throw Error("evaluate: the seeder gave " + std::to_string(x.size()) + " values for test instance " + std::to_string(i) +
                  ", expected " + std::to_string(o.samples) + " x " + std::to_string(dim));
    InstanceMetrics m;
    m.instance = i;
    m.seeds = o.samples;
    m.references = int(refs[std::size_t(i)].size() / std::size_t(dim));
    Mean err;
    for (int s = 0; s < o.samples; ++s) {
      const double* xs = &x[std::size_t(s) * std::size_t(dim)];
      for (int d = 0; d < dim; ++d)
        if (!std::isfinite(xs[d])) throw Error("evaluate: a non-finite seed for test instance " + std::to_string(i) + " (seed " + std::to_string(s) + ")");
      err.add(nn::problem_violation_sq(P, xs, nullptr));
      seeds.emplace_back(xs, xs + dim);
      problem_of.push_back(int(k));
    }
    m.error = err.get();
    m.seed_precision = eval::mean_nearest_distance(P.variables(), dim, x, refs[std::size_t(i)], o.weights, threads);
    m.seed_coverage = eval::mean_nearest_distance(P.variables(), dim, refs[std::size_t(i)], x, o.weights, threads);
    m.reference_scale = eval::mean_nearest_other(P.variables(), dim, refs[std::size_t(i)], o.weights, threads);
    std::vector<int> ref_modes;
    for (int r = 0; r < m.references; ++r) ref_modes.push_back(task.classify_mode(P, &refs[std::size_t(i)][std::size_t(r) * std::size_t(dim)]));
    m.reference_modes = int(std::set<int>(ref_modes.begin(), ref_modes.end()).size());
    m.success_rate = m.solution_precision = m.solution_coverage = m.mode_coverage = kNaN;
    table.instances.push_back(m);
    if (!o.project) continue;
  }

  if (o.project) {
    PoolOptions pool;
    pool.workers = o.workers;
    std::vector<ProjectionResult> res;
    if (o.projector == "ipopt") {
      res = project_all(pp, problem_of, seeds, o.projection, pool);
    } else {
      // the batched projector takes one problem a call: each instance's seeds in turn, their
      // results put back in the seeds' order
      res.resize(seeds.size());
      for (std::size_t k = 0; k < chosen.size(); ++k) {
        std::vector<std::vector<double>> mine;
        std::vector<std::size_t> where;
        for (std::size_t s = 0; s < seeds.size(); ++s)
          if (problem_of[s] == int(k)) mine.push_back(seeds[s]), where.push_back(s);
        std::vector<ProjectionResult> r = project_with(o.projector, *pp[k], mine, o.projection, pool);
        for (std::size_t j = 0; j < where.size(); ++j) res[where[j]] = std::move(r[j]);
      }
    }
    for (std::size_t k = 0; k < chosen.size(); ++k) {
      InstanceMetrics& m = table.instances[k];
      const Problem& P = *problems[k];
      const int dim = P.num_variables();
      std::vector<double> sol;
      std::vector<int> modes, ref_modes;
      for (std::size_t s = 0; s < res.size(); ++s) {
        if (problem_of[s] != int(k) || !res[s].feasible) continue;
        sol.insert(sol.end(), res[s].x.begin(), res[s].x.end());
        modes.push_back(task.classify_mode(P, res[s].x.data()));
      }
      const auto& ref = refs[std::size_t(m.instance)];
      for (int r = 0; r < m.references; ++r) ref_modes.push_back(task.classify_mode(P, &ref[std::size_t(r) * std::size_t(dim)]));
      m.feasible = int(modes.size());
      m.success_rate = double(m.feasible) / double(m.seeds);
      m.solution_precision = eval::mean_nearest_distance(P.variables(), dim, sol, ref, o.weights, threads);
      m.solution_coverage = eval::mean_nearest_distance(P.variables(), dim, ref, sol, o.weights, threads);
      m.mode_coverage = eval::mode_coverage(modes, ref_modes);
      const std::set<int> rs(ref_modes.begin(), ref_modes.end());
      m.modes_reached = 0;
      for (int c : std::set<int>(modes.begin(), modes.end())) m.modes_reached += int(rs.count(c));
    }
  }

  Mean e, sp, sc, sr, op, oc, mc, rs;
  InstanceMetrics& t = table.mean;
  t.instance = -1;
  for (const InstanceMetrics& m : table.instances) {
    e.add(m.error), sp.add(m.seed_precision), sc.add(m.seed_coverage), sr.add(m.success_rate);
    op.add(m.solution_precision), oc.add(m.solution_coverage), mc.add(m.mode_coverage), rs.add(m.reference_scale);
    t.references += m.references, t.seeds += m.seeds, t.feasible += m.feasible;
    t.reference_modes += m.reference_modes, t.modes_reached += m.modes_reached;
    table.solution_metric_instances += std::isfinite(m.solution_precision) ? 1 : 0;
  }
  t.error = e.get(), t.seed_precision = sp.get(), t.seed_coverage = sc.get(), t.success_rate = sr.get();
  t.solution_precision = op.get(), t.solution_coverage = oc.get(), t.mode_coverage = mc.get(), t.reference_scale = rs.get();
  return table;
}

std::string evaluation_table_text(const EvaluationTable& table) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "%-8s %5s %5s %10s %9s %9s %8s %9s %9s %9s %9s\n", "instance", "refs", "seeds", "error",
                "seed_prec", "seed_cov", "success", "sol_prec", "sol_cov", "mode_cov", "ref_scale");
  out += line;
  auto row = [&](const std::string& name, const InstanceMetrics& m) {
    std::snprintf(line, sizeof line, "%-8s %5d %5d %10.4g %9.4f %9.4f %8.3f %9.4f %9.4f %9.3f %9.4f\n", name.c_str(), m.references,
                  m.seeds, m.error, m.seed_precision, m.seed_coverage, m.success_rate, m.solution_precision, m.solution_coverage,
                  m.mode_coverage, m.reference_scale);
    out += line;
  };
  for (const InstanceMetrics& m : table.instances) row(std::to_string(m.instance), m);
  row("mean", table.mean);
  return out;
}

std::string evaluation_table_json(const EvaluationTable& table, const EvaluationOptions& o) {
  using nlohmann::json;
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  auto one = [&](const InstanceMetrics& m) {
    return json{{"instance", m.instance},
                {"references", m.references},
                {"seeds", m.seeds},
                {"feasible", m.feasible},
                {"error", num(m.error)},
                {"seed_precision", num(m.seed_precision)},
                {"seed_coverage", num(m.seed_coverage)},
                {"success_rate", num(m.success_rate)},
                {"solution_precision", num(m.solution_precision)},
                {"solution_coverage", num(m.solution_coverage)},
                {"reference_modes", m.reference_modes},
                {"modes_reached", m.modes_reached},
                {"mode_coverage", num(m.mode_coverage)},
                {"reference_scale", num(m.reference_scale)}};
  };
  json inst = json::array();
  for (const InstanceMetrics& m : table.instances) inst.push_back(one(m));
  json mean = one(table.mean);
  mean.erase("instance");
  return json{{"task", table.task},
              {"test_instances", table.instances.size()},
              {"samples_per_instance", o.samples},
              {"projected", o.project},
              {"projector", o.project ? json(o.projector) : json(nullptr)},
              {"solution_metric_instances", table.solution_metric_instances},
              {"metric", {{"position_weight_per_m", o.weights.position},
                          {"rotation_weight_per_rad", o.weights.rotation},
                          {"joint_weight_per_rad", o.weights.joint}}},
              {"mean", mean},
              {"instances", inst}}
      .dump(2);
}

}  // namespace dgcs
