// The Ipopt TNLP of the projection (projector.h).
#include <dlfcn.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <algorithm>
#include <exception>
#include <limits>
#include <mutex>
#include <string>
#include <vector>

#include "IpIpoptApplication.hpp"
#include "IpTNLP.hpp"
#include "dgcs/error.h"
#include "dgcs/projection/batched.h"
#include "dgcs/projection/projector.h"

namespace dgcs {

namespace {

using Clock = std::chrono::steady_clock;
using Ipopt::Index;
using Ipopt::Number;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

class ProjectionTNLP final : public Ipopt::TNLP {
 public:
  ProjectionTNLP(const Problem& problem, const std::vector<double>& seed, const ProjectionOptions& opt,
                 Clock::time_point t0)
      : P_(problem), seed_(seed), opt_(opt), t0_(t0), n_(problem.num_variables()), m_(problem.num_constraints()),
        nnz_(problem.jacobian_nnz()), f_(m_), jac_(nnz_), x_cached_(n_), x_out_(seed) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = n_;
    m = m_;
    nnz_jac_g = nnz_;
    nnz_h_lag = opt_.hessian == HessianMode::kObjectiveOnly ? n_
                : opt_.hessian == HessianMode::kFiniteDifference ? n_ * (n_ + 1) / 2 : 0;
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
    const auto& lo = P_.lower();
    const auto& hi = P_.upper();
    for (int i = 0; i < n; ++i) { x_l[i] = lo[i]; x_u[i] = hi[i]; }
    for (const auto& b : P_.blocks())
      for (int r = 0; r < b.rows; ++r) {
        g_l[b.row + r] = b.type == ConstraintType::kEquality ? 0.0 : -1e20;  // -1e20: Ipopt's -inf
        g_u[b.row + r] = 0.0;
      }
    (void)m;
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index, bool init_lambda,
                          Number*) override {
    if (!init_x || init_z || init_lambda) return false;
    for (int i = 0; i < n; ++i) x[i] = seed_[i];
    return true;
  }

  bool eval_f(Index n, const Number* x, bool, Number& obj) override {
    double s = 0;
    for (int i = 0; i < n; ++i) { const double d = x[i] - seed_[i]; s += d * d; }
    obj = s;
    return std::isfinite(s);
  }

  bool eval_grad_f(Index n, const Number* x, bool, Number* g) override {
    for (int i = 0; i < n; ++i) g[i] = 2 * (x[i] - seed_[i]);
    return all_finite(g, n);
  }

  bool eval_g(Index n, const Number* x, bool new_x, Index m, Number* g) override {
    if (!evaluate_at(x, new_x)) return false;
    std::memcpy(g, f_.data(), sizeof(double) * m);
    (void)n;
    return true;
  }

  bool eval_jac_g(Index n, const Number* x, bool new_x, Index, Index nele, Index* iRow, Index* jCol,
                  Number* values) override {
    if (!values) {
      try {
        P_.jacobian_structure(iRow, jCol);
      } catch (const std::exception& e) {
        note_error(std::string("jacobian_structure: ") + e.what());
        return false;
      }
      return true;
    }
    if (!evaluate_at(x, new_x)) return false;
    std::memcpy(values, jac_.data(), sizeof(double) * nele);
    (void)n;
    return true;
  }

  bool eval_h(Index n, const Number* x, bool new_x, Number obj_factor, Index, const Number* lambda, bool, Index,
              Index* iRow, Index* jCol, Number* values) override {
    if (opt_.hessian == HessianMode::kFiniteDifference) return eval_h_fd(n, x, new_x, obj_factor, lambda, iRow, jCol, values);
    // Objective-only Hessian: 2 I (obj_factor * 2 on the diagonal); constraint curvature ignored.
    if (!values) {
      for (int i = 0; i < n; ++i) iRow[i] = jCol[i] = i;
    } else {
      for (int i = 0; i < n; ++i) values[i] = 2 * obj_factor;
    }
    return true;
  }

  // The Hessian of the Lagrangian, obj_factor * 2 I + sum_i lambda_i d2 phi_i, its constraint part
  // by forward differences of the exact gradient J(x)^T lambda: column j is
  // (J(x + h e_j)^T lambda - J(x)^T lambda) / h, h = 1e-7 (x is O(1): metres, radians, unit
  // quaternions), then symmetrized. n extra Jacobian evaluations a Hessian. Dense lower triangle.
  bool eval_h_fd(Index n, const Number* x, bool new_x, Number obj_factor, const Number* lambda, Index* iRow,
                 Index* jCol, Number* values) {
    if (!values) {
      int k = 0;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j <= i; ++j) { iRow[k] = i; jCol[k] = j; ++k; }
      return true;
    }
    if (jrow_.empty()) {
      jrow_.resize(nnz_);
      jcol_.resize(nnz_);
      P_.jacobian_structure(jrow_.data(), jcol_.data());
    }
    if (!evaluate_at(x, new_x)) return false;
    auto jt_lambda = [&](const std::vector<double>& jac, std::vector<double>& out) {
      std::fill(out.begin(), out.end(), 0.0);
      for (int e = 0; e < nnz_; ++e) out[jcol_[e]] += jac[e] * lambda[jrow_[e]];
    };
    g0_.resize(n);
    g1_.resize(n);
    H_.assign(size_t(n) * n, 0.0);
    xh_.assign(x, x + n);
    fh_.resize(m_);
    jh_.resize(nnz_);
    jt_lambda(jac_, g0_);
    const double h = 1e-7;
    for (int j = 0; j < n; ++j) {
      xh_[j] = x[j] + h;
      try {
        P_.evaluate(xh_.data(), fh_.data(), jh_.data());
      } catch (const std::exception& e) {
        note_error(std::string("evaluation threw: ") + e.what());
        return false;
      }
      xh_[j] = x[j];
      if (!all_finite(jh_.data(), nnz_)) {
        note_error("Hessian evaluation produced NaN or Inf");
        return false;
      }
      jt_lambda(jh_, g1_);
      for (int i = 0; i < n; ++i) H_[size_t(i) * n + j] = (g1_[i] - g0_[i]) / h;
    }
    int k = 0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j <= i; ++j)
        values[k++] = 0.5 * (H_[size_t(i) * n + j] + H_[size_t(j) * n + i]) + (i == j ? 2 * obj_factor : 0.0);
    return true;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number inf_pr, Number, Number, Number, Number,
                             Number, Number, Index, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    if (opt_.record_infeasibility) trace_.push_back(inf_pr);
    if (opt_.time_budget_ms > 0 && ms_since(t0_) > opt_.time_budget_ms) {
      over_budget_ = true;
      return false;
    }
    if (opt_.stall_iterations > 0) {
      // best_[k]: the smallest inf_pr of callbacks 0..k (one per iteration, a few more around a
      // restoration phase: k counts callbacks, as ProjectionResult::infeasibility does).
      const double prev = best_.empty() ? inf_pr : best_.back();
      best_.push_back(std::isfinite(inf_pr) ? std::min(prev, inf_pr) : prev);
      const int k = int(best_.size()) - 1, K = opt_.stall_iterations;
      if (k >= K && best_[size_t(k)] > opt_.stall_factor * best_[size_t(k - K)] &&
          !(inf_pr <= opt_.stall_min_infeasibility)) {
        stalled_ = true;
        stall_msg_ = "stopped early: infeasibility " + std::to_string(inf_pr) + " at iteration " + std::to_string(iter) +
                     ", best " + std::to_string(best_[size_t(k)]) + " (not below " + std::to_string(opt_.stall_factor) +
                     " x " + std::to_string(best_[size_t(k - K)]) + " of " + std::to_string(K) + " iterations before)";
        return false;
      }
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    if (x) x_out_.assign(x, x + n);
  }

  const std::vector<double>& x_out() const { return x_out_; }
  int iterations() const { return iterations_; }
  bool over_budget() const { return over_budget_; }
  bool stalled() const { return stalled_; }
  const std::string& stall_message() const { return stall_msg_; }
  std::vector<double>& trace() { return trace_; }
  const std::string& error() const { return error_; }

 private:
  // phi and its Jacobian at x, cached: Ipopt asks for g and then the Jacobian at the same point.
  bool evaluate_at(const Number* x, bool new_x) {
    if (!new_x && have_cache_ && std::memcmp(x, x_cached_.data(), sizeof(double) * n_) == 0) return cache_ok_;
    std::memcpy(x_cached_.data(), x, sizeof(double) * n_);
    have_cache_ = true;
    cache_ok_ = false;
    try {
      P_.evaluate(x, f_.data(), jac_.data());
    } catch (const std::exception& e) {
      note_error(std::string("evaluation threw: ") + e.what());
      return false;
    } catch (...) {
      note_error("evaluation threw a non-standard exception");
      return false;
    }
    if (!all_finite(f_.data(), m_) || !all_finite(jac_.data(), nnz_)) {
      note_error("evaluation produced NaN or Inf");
      return false;
    }
    cache_ok_ = true;
    return true;
  }
  void note_error(const std::string& e) {
    if (error_.empty()) error_ = e;
  }

  const Problem& P_;
  const std::vector<double>& seed_;
  const ProjectionOptions& opt_;
  Clock::time_point t0_;
  int n_, m_, nnz_;
  std::vector<double> f_, jac_, x_cached_, x_out_;
  std::vector<int> jrow_, jcol_;                     // Jacobian structure (finite-difference Hessian)
  std::vector<double> g0_, g1_, H_, xh_, fh_, jh_;   // its work space
  std::vector<double> trace_, best_;               // inf_pr per iteration; its running minimum
  std::string stall_msg_;
  bool have_cache_ = false, cache_ok_ = false, over_budget_ = false, stalled_ = false;
  int iterations_ = 0;
  std::string error_;
};

}  // namespace

// Ipopt 3.11's run-time loader of HSL solvers (IpoptConfig: HAVE_LINEARSOLVERLOADER).
extern "C" {
int LSL_loadHSL(const char* libname, char* msgbuf, int msglen);
int LSL_isHSLLoaded();
char* LSL_HSLLibraryName();
}

std::string dense_solver_library_path() {
  Dl_info info{};
  if (!dladdr(reinterpret_cast<void*>(&dense_solver_library_path), &info) || !info.dli_fname)
    throw Error("linear_solver dense: cannot find the folder of libdgcs_projection.so (dladdr failed)");
  std::string self = info.dli_fname;
  const auto slash = self.rfind('/');
  const std::string dir = slash == std::string::npos ? std::string(".") : self.substr(0, slash);
  return dir + "/libdgcs_hsl.so";
}

namespace {

// Loads libdgcs_hsl.so into Ipopt's loader once per process; throws when that fails or when
// another HSL library was loaded before.
void load_dense_solver() {
  static std::mutex mu;
  static std::string loaded;  // the path loaded, or empty
  std::lock_guard<std::mutex> lock(mu);
  const std::string path = dense_solver_library_path();
  if (!loaded.empty()) return;
  if (LSL_isHSLLoaded())
    throw Error(std::string("linear_solver dense: Ipopt has already loaded another HSL library (") +
                (LSL_HSLLibraryName() ? LSL_HSLLibraryName() : "?") + "), not " + path);
  char msg[512] = {0};
  if (LSL_loadHSL(path.c_str(), msg, int(sizeof msg)) != 0)
    throw Error("linear_solver dense: loading " + path + " failed: " + msg);
  loaded = path;
}

}  // namespace

std::string ipopt_status_name(int s) {
  switch (s) {
    case 0: return "Solve_Succeeded";
    case 1: return "Solved_To_Acceptable_Level";
    case 2: return "Infeasible_Problem_Detected";
    case 3: return "Search_Direction_Becomes_Too_Small";
    case 4: return "Diverging_Iterates";
    case 5: return "User_Requested_Stop";
    case 6: return "Feasible_Point_Found";
    case -1: return "Maximum_Iterations_Exceeded";
    case -2: return "Restoration_Failed";
    case -3: return "Error_In_Step_Computation";
    case -4: return "Maximum_CpuTime_Exceeded";
    case -10: return "Not_Enough_Degrees_Of_Freedom";
    case -11: return "Invalid_Problem_Definition";
    case -12: return "Invalid_Option";
    case -13: return "Invalid_Number_Detected";
    case -100: return "Unrecoverable_Exception";
    case -101: return "NonIpopt_Exception_Thrown";
    case -102: return "Insufficient_Memory";
    case -199: return "Internal_Error";
    case kStatusNotRun: return "Not_Run";
    case kStatusWorkerCrashed: return "Worker_Crashed";
    case kStatusWatchdogKilled: return "Watchdog_Killed";
    case kStatusCancelled: return "Cancelled";
    case kStatusBatchedConverged: return "Batched_Converged";
    case kStatusBatchedStalled: return "Batched_Stalled";
    case kStatusBatchedMaxIter: return "Batched_Maximum_Iterations";
    case kStatusBatchedNonFinite: return "Batched_NaN_Or_Inf";
    case kStatusBatchedLayoutMismatch: return "Batched_Layout_Mismatch";
    case kStatusBatchedCancelled: return "Batched_Cancelled";
    default: return "Unknown(" + std::to_string(s) + ")";
  }
}

void validate(const ProjectionOptions& o) {
  DGCS_CHECK(o.tol > 0 && std::isfinite(o.tol), "projection option tol must be > 0");
  DGCS_CHECK(o.constr_viol_tol > 0 && std::isfinite(o.constr_viol_tol), "projection option constr_viol_tol must be > 0");
  DGCS_CHECK(o.max_iter >= 0, "projection option max_iter must be >= 0");
  DGCS_CHECK(std::isfinite(o.time_budget_ms), "projection option time_budget_ms must be finite");
  DGCS_CHECK(o.feasibility_tolerance >= 0 && std::isfinite(o.feasibility_tolerance),
             "projection option feasibility_tolerance must be >= 0");
  DGCS_CHECK(o.limited_memory_max_history > 0, "projection option limited_memory_max_history must be > 0");
  DGCS_CHECK(o.stall_iterations >= 0, "projection option stall_iterations must be >= 0 (0: no early stop)");
  DGCS_CHECK(o.stall_factor > 0 && o.stall_factor <= 1, "projection option stall_factor must be in (0, 1]");
  DGCS_CHECK(o.stall_min_infeasibility >= 0 && std::isfinite(o.stall_min_infeasibility),
             "projection option stall_min_infeasibility must be >= 0");
  DGCS_CHECK(o.mumps_mem_percent >= 0, "projection option mumps_mem_percent must be >= 0");
  DGCS_CHECK(!o.linear_solver.empty(), "projection option linear_solver must not be empty");
}

struct Projector::Impl {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
};

Projector::Projector(const ProjectionOptions& options) : options_(options), impl_(new Impl) {
  validate(options_);
  impl_->app = IpoptApplicationFactory();
  Ipopt::OptionsList& o = *impl_->app->Options();
  bool ok = true;
  ok &= o.SetStringValue("sb", "yes");  // no banner
  ok &= o.SetIntegerValue("print_level", options_.print_level);
  ok &= o.SetNumericValue("tol", options_.tol);
  ok &= o.SetNumericValue("constr_viol_tol", options_.constr_viol_tol);
  ok &= o.SetIntegerValue("max_iter", options_.max_iter);
  if (options_.time_budget_ms > 0) ok &= o.SetNumericValue("max_cpu_time", options_.time_budget_ms / 1000.0);
  if (options_.linear_solver == "dense") {
    // Our block LDL^T (libdgcs_hsl.so) behind Ipopt's MA27 interface. It reports its exact
    // storage needs, so no over-allocation (Ipopt's default factor is 5); no MC19 scaling
    // (the library has none).
    load_dense_solver();
    ok &= o.SetStringValue("linear_solver", "ma27");
    ok &= o.SetNumericValue("ma27_la_init_factor", 1.0);
    ok &= o.SetStringValue("linear_system_scaling", "none");
  } else {
    ok &= o.SetStringValue("linear_solver", options_.linear_solver);
  }
  ok &= o.SetStringValue("mu_strategy", options_.mu_strategy);
  if (options_.linear_solver == "mumps") ok &= o.SetIntegerValue("mumps_mem_percent", options_.mumps_mem_percent);
  if (options_.hessian == HessianMode::kLimitedMemory) {
    ok &= o.SetStringValue("hessian_approximation", "limited-memory");
    ok &= o.SetIntegerValue("limited_memory_max_history", options_.limited_memory_max_history);
  } else if (options_.hessian == HessianMode::kObjectiveOnly) {
    ok &= o.SetStringValue("hessian_approximation", "exact");
    ok &= o.SetStringValue("hessian_constant", "yes");
  } else {
    ok &= o.SetStringValue("hessian_approximation", "exact");
  }
  if (!ok) throw Error("Ipopt refused an option of ProjectionOptions (see the values set in projector.h)");
  const Ipopt::ApplicationReturnStatus st = impl_->app->Initialize();
  if (st != Ipopt::Solve_Succeeded)
    throw Error("Ipopt failed to initialize: " + ipopt_status_name(int(st)));
}

Projector::~Projector() = default;

ProjectionResult Projector::project(const Problem& problem, const std::vector<double>& seed_in) {
  const auto t0 = Clock::now();
  ProjectionResult r;
  r.x = seed_in;
  const int n = problem.num_variables();
  if (int(seed_in.size()) != n) {
    r.error = "seed has " + std::to_string(seed_in.size()) + " values, the problem " + std::to_string(n);
    r.max_violation = std::numeric_limits<double>::infinity();
    return r;
  }
  const std::vector<double> seed = wrap_seed_yaws(problem, seed_in);
  Ipopt::SmartPtr<ProjectionTNLP> nlp = new ProjectionTNLP(problem, seed, options_, t0);
  try {
    r.status = int(impl_->app->OptimizeTNLP(Ipopt::GetRawPtr(nlp)));
  } catch (const std::exception& e) {
    r.status = int(Ipopt::NonIpopt_Exception_Thrown);
    r.error = std::string("exception from Ipopt: ") + e.what();
  } catch (...) {
    r.status = int(Ipopt::Unrecoverable_Exception);
    r.error = "unknown exception from Ipopt";
  }
  r.x = nlp->x_out();
  r.iterations = nlp->iterations();
  if (r.error.empty()) r.error = nlp->error();
  if (nlp->over_budget() && r.error.empty())
    r.error = "time budget exceeded (" + std::to_string(options_.time_budget_ms) + " ms)";
  if (r.status == int(Ipopt::Maximum_CpuTime_Exceeded) && r.error.empty()) r.error = "CPU time budget exceeded";
  r.stopped_early = nlp->stalled();
  if (r.stopped_early && r.error.empty()) r.error = nlp->stall_message();
  r.infeasibility = std::move(nlp->trace());
  double obj = 0;
  for (int i = 0; i < n; ++i) { const double d = r.x[i] - seed[i]; obj += d * d; }
  r.objective = obj;
  try {
    r.max_violation = check_violation(problem, r.x.data()).max_violation();
  } catch (const std::exception& e) {
    r.max_violation = std::numeric_limits<double>::infinity();
    if (r.error.empty()) r.error = std::string("violation check threw: ") + e.what();
  }
  if (!std::isfinite(r.max_violation)) r.max_violation = std::numeric_limits<double>::infinity();
  r.feasible = r.max_violation <= options_.feasibility_tolerance;
  r.wall_ms = ms_since(t0);
  return r;
}

ProjectionResult project(const Problem& problem, const std::vector<double>& seed, const ProjectionOptions& options) {
  Projector p(options);
  return p.project(problem, seed);
}

}  // namespace dgcs
