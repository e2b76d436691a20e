// The batched projector, written once for host and device (issue 15): one problem per call of
// project_one, T = float or double, every buffer given by the caller (no allocation, no
// std:: containers, no exceptions), so a CUDA kernel can run one problem per thread or thread
// group on slices of global memory; on the CPU, batched.h runs it over threads.
//
// The problem: min ||x - x~||^2  s.t.  phi_eq(x) = 0, phi_ineq(x) <= 0, lower <= x <= upper,
// phi and its block-sparse Jacobian from a task's evaluation template (block_sinks.h: an Eval
// with Vars, Params<T> and evaluate<T, Sink>).
//
// The method: a projected Levenberg-Marquardt / Gauss-Newton iteration on the active rows, with
// a proximal pull to the seed that fades out. At x, with r the active residual (equality rows:
// phi; inequality rows with phi > -ineq_target: phi + ineq_target, i.e. pushed to just inside;
// the other inequality rows drop out) and J_A their rows of the Jacobian, the step solves
//     (J_A^T J_A + (w + mu) I) dx = -(J_A^T r + w (x - x~))
// by a dense Cholesky factorization (n x n, n = 28..62, always symmetric positive definite):
//   - it is the minimizer of ||r + J_A dx||^2 + w ||x + dx - x~||^2 + mu ||dx||^2: with w and mu
//     small, the minimum-norm correction of the linearized constraints (the first-order
//     projection of x onto them), kept close to the seed by w; w starts at seed_pull and is
//     multiplied by seed_pull_decay (0.1) every iteration, so late iterations are pure Gauss-Newton and
//     converge quadratically to phi = 0 where J_A has full row rank;
//   - Gauss-Newton because the constraints' second derivatives are not implemented (the same
//     reason Ipopt runs on L-BFGS here); the objective's Hessian 2 I is what w adds;
//   - mu is Levenberg-Marquardt's damping: a trial step is accepted when the merit
//     sum eq phi^2 + sum ineq max(0, phi)^2 decreases (mu / 3, floor mu_min), refused
//     otherwise (mu x 4, same J, new factorization; past mu_max the problem has stalled);
//   - bounds: the trial point is x + dx clipped to [lower, upper]; a variable at a bound whose
//     step points outward is held there (its row and column of the system replaced by the
//     identity, right-hand side 0) and the step solved again once (projected Newton);
//   - a fixed-size dense system (no pivoting, no inertia, no active-set combinatorics) is the
//     same work every iteration for every problem: what a GPU thread group wants.
// Early exit per problem: converged when max violation <= tol; stalled when the smallest
// violation seen has not shrunk by stall_factor over the last stall_iterations iterations while
// it is above stall_floor, or mu passed mu_max; max_iter; a NaN / Inf in phi.
// Nothing here certifies: batched.h re-checks every result with check_violation in double.
#pragma once

#include <cmath>

#include "dgcs/math/se3.h"  // DGCS_HD
#include "dgcs/problem/block_sinks.h"

namespace dgcs::batched {

// kCancelled: the GPU warp kernel's stop rule (BatchedOptions::stop_after_converged) ended it.
enum Status : int { kConverged = 0, kStalled = 1, kMaxIter = 2, kNonFinite = 3, kLayoutMismatch = 4, kCancelled = 5 };

template <class T>
struct Settings {
  int max_iter = 100;
  T tol = T(1e-9);            // converged when max violation (eq |phi|, ineq max(0, phi)) <= tol
  T ineq_target = T(1e-8);    // violated inequality rows are pushed to phi = -ineq_target
  T seed_pull = T(1);         // w at iteration 0
  T seed_pull_decay = T(0.1); // w *= this every iteration
  T mu0 = T(1e-4), mu_min = T(1e-12), mu_max = T(1e6);
  int stall_iterations = 15;
  T stall_factor = T(0.5);
  T stall_floor = T(1e-3);
};

// One problem's data besides the task's parameters (all host or all device memory).
template <class T>
struct Layout {
  int n = 0, m = 0, nnz = 0, blocks = 0;  // the Problem's num_variables, num_constraints, jacobian_nnz, blocks
  const unsigned char* row_ineq = nullptr; // m: 1 for an inequality row
  const T* lower = nullptr;                // n
  const T* upper = nullptr;                // n
};

// Work space of one problem: work_reals values of T, work_ints ints and m flags.
DGCS_HD constexpr long work_reals(int n, int m, int nnz, int stall_iterations) {
  return 2L * m + 2L * nnz + 3L * n + 1L * n * n + (stall_iterations + 1);
}
DGCS_HD constexpr long work_ints(int n, int blocks) { return 3L * blocks + n; }

template <class T>
struct Work {
  T* reals = nullptr;            // work_reals(...)
  int* ints = nullptr;           // work_ints(...)
  unsigned char* flags = nullptr; // m
};

// Records each block's first row, rows and variable mask while writing f and the Jacobian
// values consecutively (ArraySink's layout). Capacities from the Layout; a template that emits
// more than the layout holds sets `overflow` and writes over the start (never out of bounds:
// no block of a task is larger than its whole problem).
template <class T, class Vars>
struct RecordSink {
  T* f;
  T* J;  // nullptr: values only
  int* brow;
  int* brows;
  int* bmask;
  int m_cap, nnz_cap, b_cap;
  int row = 0, nnz = 0, nb = 0;
  bool overflow = false;
  DGCS_HD T* begin(int, int, int rows, int var_mask, T*& Jout) {
    const int vals = rows * blocks::block_cols<Vars>(var_mask);
    if (row + rows > m_cap || nnz + vals > nnz_cap || nb >= b_cap) {
      overflow = true;
      row = nnz = nb = 0;
    }
    brow[nb] = row;
    brows[nb] = rows;
    bmask[nb] = var_mask;
    ++nb;
    T* out = f + row;
    row += rows;
    if (J) {
      Jout = J + nnz;
      for (int i = 0; i < vals; ++i) Jout[i] = T(0);
    } else {
      Jout = nullptr;
    }
    nnz += vals;
    return out;
  }
};

namespace detail {

template <class T>
DGCS_HD T clamp(T v, T lo, T hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}

// merit = sum eq phi^2 + sum ineq max(0, phi)^2; *viol = max violation; false on NaN / Inf.
template <class T>
DGCS_HD bool merit(const T* f, const unsigned char* ineq, int m, T* mer, T* viol) {
  T s = 0, v = 0;
  for (int i = 0; i < m; ++i) {
    if (!std::isfinite(f[i])) return false;
    const T e = ineq[i] ? (f[i] > 0 ? f[i] : T(0)) : (f[i] < 0 ? -f[i] : f[i]);
    s += e * e;
    v = e > v ? e : v;
  }
  *mer = s;
  *viol = v;
  return true;
}

// sum over k < len of a[k] b[k] in four interleaved partial sums, ((s0 + s1) + (s2 + s3)), the
// tail into s0: the Cholesky's dot products are its hot loop (perf: the single running sum's
// dependent subtractions were ~20 % of a handover projection's linear algebra), and four
// independent chains keep the adder busy.
template <class T>
DGCS_HD T dot4(const T* a, const T* b, int len) {
  T s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  int k = 0;
  for (; k + 4 <= len; k += 4) {
    s0 += a[k] * b[k];
    s1 += a[k + 1] * b[k + 1];
    s2 += a[k + 2] * b[k + 2];
    s3 += a[k + 3] * b[k + 3];
  }
  for (; k < len; ++k) s0 += a[k] * b[k];
  return (s0 + s1) + (s2 + s3);
}

// In-place Cholesky of the lower triangle of A (n x n, row-major); false when not positive.
template <class T>
DGCS_HD bool cholesky(T* A, int n) {
  for (int j = 0; j < n; ++j) {
    const T* Aj = A + j * n;
    const T d = Aj[j] - dot4(Aj, Aj, j);
    if (!(d > 0) || !std::isfinite(d)) return false;
    const T l = std::sqrt(d);
    A[j * n + j] = l;
    const T il = T(1) / l;
    for (int i = j + 1; i < n; ++i) {
      T* Ai = A + i * n;
      Ai[j] = (Ai[j] - dot4(Ai, Aj, j)) * il;
    }
  }
  return true;
}

// Solves L L^T x = b in place (b -> x).
template <class T>
DGCS_HD void cholesky_solve(const T* L, int n, T* b) {
  for (int i = 0; i < n; ++i) {
    T s = b[i];
    for (int k = 0; k < i; ++k) s -= L[i * n + k] * b[k];
    b[i] = s / L[i * n + i];
  }
  for (int i = n - 1; i >= 0; --i) {
    T s = b[i];
    for (int k = i + 1; k < n; ++k) s -= L[k * n + i] * b[k];
    b[i] = s / L[i * n + i];
  }
}

// The columns of a block: x index of each (cm, at most Vars::kNumX); returns their number.
template <class Vars>
DGCS_HD int block_columns(int mask, int* cm) {
  int cols = 0;
  for (int v = 0; v < Vars::kCount; ++v)
    if (mask & (1 << v))
      for (int k = 0; k < Vars::size(v); ++k) cm[cols++] = Vars::offset(v) + k;
  return cols;
}

// H = J_A^T J_A (lower triangle; the upper is zeroed, never read), g = J_A^T r over the rows with
// act[row]; r = phi, plus ineq_target on inequality rows (pushed to -ineq_target). The caller
// turns H into the system matrix in place (no second n x n array: half the work memory, which
// on the GPU decides whether a problem's matrix stays in cache).
template <class Vars, class T>
DGCS_HD void assemble(const Layout<T>& L, const int* brow, const int* brows, const int* bmask, const T* jv, const T* f,
                      const unsigned char* act, T ineq_target, T* H, T* g, int n) {
  for (int i = 0; i < n * n; ++i) H[i] = 0;
  for (int i = 0; i < n; ++i) g[i] = 0;
  int jo = 0;
  for (int b = 0; b < L.blocks; ++b) {
    int cm[Vars::kNumX];
    const int cols = block_columns<Vars>(bmask[b], cm);
    for (int i = 0; i < brows[b]; ++i) {
      const int row = brow[b] + i;
      if (!act[row]) continue;
      const T* Jr = jv + jo + i * cols;
      const T r = L.row_ineq[row] ? f[row] + ineq_target : f[row];
      for (int c1 = 0; c1 < cols; ++c1) {
        const T a = Jr[c1];
        if (a == T(0)) continue;
        const int j1 = cm[c1];
        g[j1] += a * r;
        // cm ascends (block_columns), so j2 <= j1 is c2 <= c1
        T* Hrow = H + j1 * n;
        for (int c2 = 0; c2 <= c1; ++c2) Hrow[cm[c2]] += a * Jr[c2];
      }
    }
    jo += brows[b] * cols;
  }
}

// Inactive inequality rows whose linearization the step dx violates (phi + J dx > 0) become
// active; true when any did.
template <class Vars, class T>
DGCS_HD bool activate_predicted(const Layout<T>& L, const int* brow, const int* brows, const int* bmask, const T* jv,
                                const T* f, const T* dx, unsigned char* act) {
  bool any = false;
  int jo = 0;
  for (int b = 0; b < L.blocks; ++b) {
    int cm[Vars::kNumX];
    const int cols = block_columns<Vars>(bmask[b], cm);
    for (int i = 0; i < brows[b]; ++i) {
      const int row = brow[b] + i;
      if (act[row]) continue;
      const T* Jr = jv + jo + i * cols;
      T p = f[row];
      for (int c = 0; c < cols; ++c) p += Jr[c] * dx[cm[c]];
      if (p > 0) {
        act[row] = 1;
        any = true;
      }
    }
    jo += brows[b] * cols;
  }
  return any;
}

}  // namespace detail

// Projects `seed` (n values) onto the problem; x (n values) receives the last iterate. Returns a
// Status; *iterations the accepted-or-refused steps taken, *violation the last max violation
// (in T; batched.h certifies in double).
template <class Eval, class T>
DGCS_HD int project_one(const typename Eval::template Params<T>& params, const Layout<T>& L, const T* seed, T* x,
                        const Settings<T>& S, Work<T> work, int* iterations, T* violation) {
  using Vars = typename Eval::Vars;
  const int n = L.n, m = L.m, nnz = L.nnz, K = S.stall_iterations > 0 ? S.stall_iterations : 0;
  T* f = work.reals;
  T* ft = f + m;
  T* jv = ft + m;
  T* jvt = jv + nnz;
  T* xt = jvt + nnz;
  T* g = xt + n;
  T* dx = g + n;
  T* C = dx + n;        // n x n: J_A^T J_A, then in place the system's matrix and its factor
  T* hist = C + n * n;  // K + 1 values: the running minimum of the violation, a ring
  int* brow = work.ints;
  int* brows = brow + L.blocks;
  int* bmask = brows + L.blocks;
  int* held = bmask + L.blocks;  // n: 1 where a variable is held at a bound this step
  unsigned char* act = work.flags; // m: 1 where a row is in the step's least squares

  auto eval = [&](const T* at, T* fo, T* jo) -> bool {
    RecordSink<T, Vars> sink{fo, jo, brow, brows, bmask, m, nnz, L.blocks};
    Eval::evaluate(params, at, sink);
    return !sink.overflow && sink.row == m && sink.nnz == nnz && sink.nb == L.blocks;
  };

  for (int i = 0; i < n; ++i) x[i] = detail::clamp(seed[i], L.lower[i], L.upper[i]);
  *iterations = 0;
  *violation = T(INFINITY);
  if (!eval(x, f, jv)) return kLayoutMismatch;
  T mer = 0, viol = 0;
  if (!detail::merit(f, L.row_ineq, m, &mer, &viol)) return kNonFinite;
  *violation = viol;
  T w = S.seed_pull, mu = S.mu0, best = viol;
  for (int it = 0;; ++it) {
    if (viol <= S.tol) return kConverged;
    if (it >= S.max_iter) return kMaxIter;
    best = viol < best ? viol : best;
    if (K > 0) {
      hist[it % (K + 1)] = best;
      if (it >= K && best > S.stall_factor * hist[(it - K) % (K + 1)] && viol > S.stall_floor) return kStalled;
    }
    // Trial steps: assemble over the active rows, factor H + (w + mu) I, hold variables pushed
    // out of their bounds, solve; inactive inequality rows the step would violate join.
    bool accepted = false;
    while (!accepted) {
      ++*iterations;
      for (int i = 0; i < m; ++i) act[i] = !L.row_ineq[i] || f[i] > -S.ineq_target;
      for (int i = 0; i < n; ++i) held[i] = 0;
      bool ok = true;
      for (int pass = 0; pass < 4 && ok; ++pass) {
        detail::assemble<Vars>(L, brow, brows, bmask, jv, f, act, S.ineq_target, C, g, n);
        for (int i = 0; i < n; ++i) g[i] += w * (x[i] - seed[i]);
        for (int i = 0; i < n; ++i)
          for (int j = 0; j <= i; ++j) {
            T& c = C[i * n + j];
            if (held[i] || held[j]) c = i == j ? T(1) : T(0);
            else if (i == j) c += w + mu;
          }
        ok = detail::cholesky(C, n);
        if (!ok) break;
        for (int i = 0; i < n; ++i) dx[i] = held[i] ? T(0) : -g[i];
        detail::cholesky_solve(C, n, dx);
        bool more = false;
        for (int i = 0; i < n; ++i)
          if (!held[i] && ((x[i] <= L.lower[i] && dx[i] < 0) || (x[i] >= L.upper[i] && dx[i] > 0))) {
            held[i] = 1;
            more = true;
          }
        if (pass < 3) more |= detail::activate_predicted<Vars>(L, brow, brows, bmask, jv, f, dx, act);
        if (!more) break;
      }
      T mer_t = 0, viol_t = 0;
      if (ok) {
        for (int i = 0; i < n; ++i) xt[i] = detail::clamp(x[i] + dx[i], L.lower[i], L.upper[i]);
        if (!eval(xt, ft, jvt)) return kLayoutMismatch;
        ok = detail::merit(ft, L.row_ineq, m, &mer_t, &viol_t) && mer_t < mer;
      }
      if (ok) {
        accepted = true;
        for (int i = 0; i < n; ++i) x[i] = xt[i];
        T* s = f; f = ft; ft = s;
        s = jv; jv = jvt; jvt = s;
        mer = mer_t;
        viol = viol_t;
        *violation = viol;
        mu = mu / 3 > S.mu_min ? mu / 3 : S.mu_min;
      } else {
        mu *= 4;
        if (mu > S.mu_max) return kStalled;
        if (*iterations >= 4 * S.max_iter) return kMaxIter;
      }
    }
    w *= S.seed_pull_decay;
  }
}

// One seed as the drivers run it (the CPU's batched.cpp and the GPU's projection_batched.cu call
// this, so both take the same steps): use_float false, project_one in double from `seed` with
// sd; true, project_one in float from float(seed) with sf (fseed, fx: n floats of work), then the
// double polish with sp from double of the float iterate (dseed: n doubles of work), unless the
// float pass stalled or met a NaN / Inf: then x is the float iterate. wf and wd may share memory
// (the float pass ends before the polish starts). x: n doubles, the result; returns the Status,
// *iterations the float and double passes' together.
template <class Eval>
DGCS_HD int project_seed(const typename Eval::template Params<float>& pf, const typename Eval::template Params<double>& pd,
                         const Layout<float>& Lf, const Layout<double>& Ld, const double* seed, bool use_float,
                         const Settings<float>& sf, const Settings<double>& sd, const Settings<double>& sp,
                         Work<float> wf, Work<double> wd, float* fseed, float* fx, double* dseed, double* x,
                         int* iterations) {
  const int n = Ld.n;
  double viol = 0;
  *iterations = 0;
  if (!use_float) return project_one<Eval, double>(pd, Ld, seed, x, sd, wd, iterations, &viol);
  for (int k = 0; k < n; ++k) fseed[k] = float(seed[k]);
  float vf = 0;
  const int sfl = project_one<Eval, float>(pf, Lf, fseed, fx, sf, wf, iterations, &vf);
  for (int k = 0; k < n; ++k) dseed[k] = double(fx[k]);
  if (sfl == kStalled || sfl == kNonFinite) {
    for (int k = 0; k < n; ++k) x[k] = dseed[k];
    return sfl;
  }
  int it2 = 0;
  const int st = project_one<Eval, double>(pd, Ld, dseed, x, sp, wd, &it2, &viol);
  *iterations += it2;
  return st;
}

}  // namespace dgcs::batched
