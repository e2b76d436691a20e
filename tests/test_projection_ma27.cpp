// libdgcs_hsl.so (core/projection/src/hsl/hsl_dense_ldlt.cpp): the MA27 entry points called directly on
// random symmetric indefinite systems (residual, inertia against LAPACK's dsyev, singularity,
// too-small LA / LIW), and the projection with linear_solver "dense" against MUMPS.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/projection/projector.h"
#include "fixtures.h"

using namespace dgcs;

namespace {

using IdFn = void (*)(int*, double*);
using AdFn = void (*)(const int*, const int*, const int*, const int*, int*, const int*, int*, int*, int*, int*,
                      const int*, const double*, int*, double*);
using BdFn = void (*)(const int*, const int*, const int*, const int*, double*, const int*, int*, const int*, int*,
                      const int*, int*, int*, const int*, const double*, int*);
using CdFn = void (*)(const int*, const double*, const int*, const int*, const int*, double*, const int*, double*,
                      int*, const int*, const int*, const double*);
using DsyevFn = void (*)(const char*, const char*, const int*, double*, const int*, double*, double*, const int*,
                         int*, std::size_t, std::size_t);

struct Lib {
  IdFn id = nullptr;
  AdFn ad = nullptr;
  BdFn bd = nullptr;
  CdFn cd = nullptr;
  DsyevFn dsyev = nullptr;
};

const Lib& lib() {
  static const Lib l = [] {
    Lib r;
    void* h = dlopen(dense_solver_library_path().c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) return r;
    r.id = reinterpret_cast<IdFn>(dlsym(h, "ma27id_"));
    r.ad = reinterpret_cast<AdFn>(dlsym(h, "ma27ad_"));
    r.bd = reinterpret_cast<BdFn>(dlsym(h, "ma27bd_"));
    r.cd = reinterpret_cast<CdFn>(dlsym(h, "ma27cd_"));
    void* lp = dlopen("liblapack.so.3", RTLD_NOW | RTLD_LOCAL);
    if (lp) r.dsyev = reinterpret_cast<DsyevFn>(dlsym(lp, "dsyev_"));
    return r;
  }();
  return l;
}

struct Ma27Triplets {
  int n = 0;
  std::vector<int> irn, icn;  // 1-based
  std::vector<double> a;
  void add(int i, int j, double v) {  // either triangle
    irn.push_back(i + 1);
    icn.push_back(j + 1);
    a.push_back(v);
  }
  std::vector<double> dense() const {
    std::vector<double> M(size_t(n) * n, 0.0);
    for (size_t e = 0; e < a.size(); ++e) {
      const int i = irn[e] - 1, j = icn[e] - 1;
      M[i + size_t(j) * n] += a[e];
      if (i != j) M[j + size_t(i) * n] += a[e];
    }
    return M;
  }
};

// An Ipopt-like KKT matrix: nx variables (positive diagonal), ni inequality rows with their
// slacks (slack diagonal sigma over 12 orders of magnitude, -1 coupling, zero row diagonal),
// ne equality rows (zero diagonal), sparse random Jacobian rows; some entries split in two
// (duplicates to be summed). Or a dense random symmetric matrix.
Ma27Triplets kkt(PhiloxStream& rng, int nx, int ni, int ne, double delta_c) {
  Ma27Triplets T;
  T.n = nx + 2 * ni + ne;
  for (int i = 0; i < nx; ++i) T.add(i, i, 0.1 + rng.uniform());
  auto jac_row = [&](int r) {
    for (int j = 0; j < nx; ++j)
      if (rng.uniform() < 0.3) {
        const double v = rng.normal();
        if (rng.uniform() < 0.2) { T.add(r, j, 0.5 * v); T.add(j, r, 0.5 * v); }
        else T.add(r, j, v);
      }
  };
  for (int k = 0; k < ni; ++k) {
    const int s = nx + k, d = nx + ni + k;
    T.add(s, s, std::pow(10.0, -6 + 12 * rng.uniform()));
    T.add(d, s, -1.0);
    T.add(d, d, -delta_c);
    jac_row(d);
  }
  for (int k = 0; k < ne; ++k) {
    const int c = nx + 2 * ni + k;
    T.add(c, c, -delta_c);
    jac_row(c);
  }
  return T;
}

Ma27Triplets dense_random(PhiloxStream& rng, int n) {
  Ma27Triplets T;
  T.n = n;
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) T.add(i, j, rng.normal());
  return T;
}

struct Ma27Factor {
  std::vector<double> A;
  std::vector<int> iw, ikeep;
  int info[20] = {0};
  int nsteps = 0, maxfrt = 0;
  int icntl[30] = {0};
  double cntl[5] = {0};
  int calls = 0;
};

// ma27id/ad/bd as Ipopt calls them (retrying with the sizes asked for on -3 / -4).
Ma27Factor factorize(const Ma27Triplets& T, int la_override = -1) {
  const Lib& L = lib();
  Ma27Factor F;
  const int n = T.n, nz = int(T.a.size());
  L.id(F.icntl, F.cntl);
  F.cntl[0] = 1e-8;  // Ipopt's default pivtol
  std::vector<int> iw(size_t(2 * (2 * nz + 3 * n + 1))), iw1(2 * n);
  F.ikeep.assign(size_t(3 * n), 0);
  int liw = int(iw.size()), iflag = 0;
  double ops = 0;
  L.ad(&n, &nz, T.irn.data(), T.icn.data(), iw.data(), &liw, F.ikeep.data(), iw1.data(), &F.nsteps, &iflag, F.icntl,
       F.cntl, F.info, &ops);
  EXPECT_EQ(F.info[0], 0);
  int la = la_override > 0 ? la_override : std::max(nz, F.info[4]);
  liw = F.info[5];
  for (int attempt = 0; attempt < 5; ++attempt) {
    F.A.assign(size_t(la), 0.0);
    std::copy(T.a.begin(), T.a.end(), F.A.begin());
    F.iw.assign(size_t(liw), 0);
    ++F.calls;
    L.bd(&n, &nz, T.irn.data(), T.icn.data(), F.A.data(), &la, F.iw.data(), &liw, F.ikeep.data(), &F.nsteps,
         &F.maxfrt, iw1.data(), F.icntl, F.cntl, F.info);
    if (F.info[0] == -4) la = 2 * F.info[1];
    else if (F.info[0] == -3) liw = 2 * F.info[1];
    else break;
  }
  return F;
}

std::vector<double> solve(const Ma27Triplets& T, Ma27Factor& F, std::vector<double> b) {
  const int n = T.n, la = int(F.A.size()), liw = int(F.iw.size());
  std::vector<double> w(size_t(std::max(1, F.maxfrt)));
  std::vector<int> iw1(size_t(std::max(1, F.nsteps)));
  lib().cd(&n, F.A.data(), &la, F.iw.data(), &liw, w.data(), &F.maxfrt, b.data(), iw1.data(), &F.nsteps, F.icntl,
           F.cntl);
  return b;
}

// Negative eigenvalues and the smallest |eigenvalue| / largest (dsyev).
std::pair<int, double> eigen_inertia(const Ma27Triplets& T) {
  std::vector<double> M = T.dense(), ev(T.n), work(size_t(64 * T.n));
  int info = 0, lwork = int(work.size());
  lib().dsyev("N", "L", &T.n, M.data(), &T.n, ev.data(), work.data(), &lwork, &info, 1, 1);
  EXPECT_EQ(info, 0);
  int neg = 0;
  double mn = 1e300, mx = 0;
  for (double e : ev) {
    neg += e < 0;
    mn = std::min(mn, std::fabs(e));
    mx = std::max(mx, std::fabs(e));
  }
  return {neg, mn / mx};
}

double rel_residual(const Ma27Triplets& T, const std::vector<double>& x, const std::vector<double>& b) {
  const std::vector<double> M = T.dense();
  double r = 0, nm = 0, nx = 0, nb = 0;
  for (int i = 0; i < T.n; ++i) {
    double s = -b[i];
    for (int j = 0; j < T.n; ++j) {
      s += M[i + size_t(j) * T.n] * x[j];
      nm = std::max(nm, std::fabs(M[i + size_t(j) * T.n]));
    }
    r = std::max(r, std::fabs(s));
    nx = std::max(nx, std::fabs(x[i]));
    nb = std::max(nb, std::fabs(b[i]));
  }
  return r / (nm * nx * T.n + nb);
}

void check_system(const Ma27Triplets& T, PhiloxStream& rng, const char* what) {
  Ma27Factor F = factorize(T);
  ASSERT_EQ(F.info[0], 0) << what;
  const auto [neg, gap] = eigen_inertia(T);
  if (gap > 1e-10) {
    EXPECT_EQ(F.info[14], neg) << what << " n " << T.n;
  }
  std::vector<double> b(static_cast<size_t>(T.n));
  for (auto& v : b) v = rng.normal();
  const auto x = solve(T, F, b);
  EXPECT_LT(rel_residual(T, x, b), 1e-12) << what << " n " << T.n;
}

}  // namespace

TEST(ProjectionMa27, LibraryLoads) {
  ASSERT_TRUE(lib().id && lib().ad && lib().bd && lib().cd) << dense_solver_library_path() << ": " << dlerror();
  ASSERT_TRUE(lib().dsyev);
}

TEST(ProjectionMa27, RandomKktSystemsResidualAndInertia) {
  ASSERT_TRUE(lib().bd);
  PhiloxStream rng(2027, 3);
  for (int trial = 0; trial < 40; ++trial) {
    const int nx = 2 + int(rng.uniform() * 30), ni = int(rng.uniform() * 40), ne = int(rng.uniform() * nx * 0.6);
    const Ma27Triplets T = kkt(rng, nx, ni, ne, trial % 3 == 0 ? 1e-8 : 0.0);
    check_system(T, rng, "kkt");
  }
}

TEST(ProjectionMa27, RandomDenseSystemsResidualAndInertia) {
  ASSERT_TRUE(lib().bd);
  PhiloxStream rng(2027, 4);
  for (int n : {1, 2, 3, 7, 20, 61}) check_system(dense_random(rng, n), rng, "dense");
}

TEST(ProjectionMa27, RefactorizationReusesTheOrder) {
  // Ipopt keeps IKEEP and IW between factorizations; delayed pivots stay delayed.
  ASSERT_TRUE(lib().bd);
  PhiloxStream rng(5, 5);
  Ma27Triplets T = kkt(rng, 12, 20, 5, 0.0);
  Ma27Factor F = factorize(T);
  ASSERT_EQ(F.info[0], 0);
  for (int round = 0; round < 3; ++round) {
    for (size_t e = 0; e < T.a.size(); ++e)
      if (T.irn[e] == T.icn[e] && T.irn[e] <= 12) T.a[e] = 0.1 + rng.uniform();
    std::copy(T.a.begin(), T.a.end(), F.A.begin());
    const int n = T.n, nz = int(T.a.size()), la = int(F.A.size()), liw = int(F.iw.size());
    std::vector<int> iw1(2 * n);
    lib().bd(&n, &nz, T.irn.data(), T.icn.data(), F.A.data(), &la, F.iw.data(), &liw, F.ikeep.data(), &F.nsteps,
             &F.maxfrt, iw1.data(), F.icntl, F.cntl, F.info);
    ASSERT_EQ(F.info[0], 0);
    EXPECT_EQ(F.info[14], eigen_inertia(T).first);
    std::vector<double> b(static_cast<size_t>(n));
    for (auto& v : b) v = rng.normal();
    EXPECT_LT(rel_residual(T, solve(T, F, b), b), 1e-12);
  }
}

TEST(ProjectionMa27, SingularMatricesAreReported) {
  ASSERT_TRUE(lib().bd);
  {  // a zero row and column
    PhiloxStream rng(9, 0);
    Ma27Triplets T = dense_random(rng, 6);
    for (size_t e = 0; e < T.a.size(); ++e)
      if (T.irn[e] == 3 || T.icn[e] == 3) T.a[e] = 0;
    const Ma27Factor F = factorize(T);
    EXPECT_EQ(F.info[0], 3);
    EXPECT_EQ(F.info[1], 5);  // rank
  }
  {  // [[1 1] [1 1]] (exactly rank 1) beside a regular block
    Ma27Triplets T;
    T.n = 3;
    T.add(0, 0, 1); T.add(1, 0, 1); T.add(1, 1, 1); T.add(2, 2, -2);
    const Ma27Factor F = factorize(T);
    EXPECT_EQ(F.info[0], 3);
    EXPECT_EQ(F.info[1], 2);
  }
  {  // a KKT matrix whose equality rows are dependent (a row repeated, exact zeros)
    PhiloxStream rng(11, 0);
    Ma27Triplets T;
    T.n = 4;  // x0, x1 (diag 1), c0 = x0 + x1, c1 = x0 + x1
    T.add(0, 0, 1); T.add(1, 1, 1);
    T.add(2, 0, 1); T.add(2, 1, 1); T.add(3, 0, 1); T.add(3, 1, 1);
    T.add(2, 2, 0); T.add(3, 3, 0);
    const Ma27Factor F = factorize(T);
    EXPECT_EQ(F.info[0], 3);
    EXPECT_EQ(F.info[1], 3);
  }
}

TEST(ProjectionMa27, TooSmallLaIsReportedLikeMa27) {
  ASSERT_TRUE(lib().bd);
  PhiloxStream rng(3, 3);
  const Ma27Triplets T = kkt(rng, 10, 8, 3, 0.0);
  const Ma27Factor F = factorize(T, int(T.a.size()) + 5);
  EXPECT_EQ(F.info[0], 0);
  EXPECT_EQ(F.calls, 2);  // -4 first, then the size it asked for
}

TEST(ProjectionMa27, DenseProjectionMatchesMumps) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  ProjectionOptions dense, mumps;
  dense.linear_solver = "dense";
  mumps.linear_solver = "mumps";
  dense.time_budget_ms = mumps.time_budget_ms = 0;
  Projector pd(dense), pm(mumps);
  PhiloxStream rng(77, 0);
  int agree = 0;
  for (int trial = 0; trial < 6; ++trial) {
    auto seed = hm.x;
    for (auto& v : seed) v += 0.005 * rng.normal();
    const ProjectionResult rd = pd.project(P, seed), rm = pm.project(P, seed);
    EXPECT_TRUE(rd.feasible) << trial << ": " << rd.status_name() << " " << rd.max_violation << " " << rd.error;
    EXPECT_TRUE(rm.feasible) << trial << ": " << rm.status_name();
    double d = 0;
    for (size_t i = 0; i < seed.size(); ++i) d = std::max(d, std::fabs(rd.x[i] - rm.x[i]));
    agree += d < 1e-5;
    EXPECT_NEAR(rd.objective, rm.objective, 1e-6 + 1e-4 * rm.objective) << trial;
  }
  EXPECT_GE(agree, 5);
}

TEST(ProjectionMa27, DenseSolverLoadsFromItsFolder) {
  const std::string p = dense_solver_library_path();
  EXPECT_EQ(p.substr(p.size() - 14), "libdgcs_hsl.so");
  EXPECT_EQ(p.front(), '/');
}

// The per-thread symbolic cache (hsl_dense_ldlt.cpp, SymbolicCache): factors and solutions are
// bit-identical with it and without it (DGCS_HSL_NO_CACHE=1), for patterns interleaved A B A C
// (C: the same n and nz as A, other positions: a stale hit would give a wrong factor), with
// delays (tiny pivots force them) and refactorizations of the same pattern with new values.
TEST(ProjectionMa27, SymbolicCacheIsBitIdenticalToNoCache) {
  ASSERT_TRUE(lib().bd) << "libdgcs_hsl.so did not load";
  PhiloxStream rng(77, 0);
  const Ma27Triplets A = kkt(rng, 12, 8, 5, 1e-8), B = kkt(rng, 9, 6, 4, 0.0);
  Ma27Triplets C = A;  // same n, nz; a permuted pattern
  for (size_t e = 0; e < C.irn.size(); ++e) {
    C.irn[e] = (C.irn[e] % C.n) + 1;
    C.icn[e] = (C.icn[e] % C.n) + 1;
  }
  Ma27Triplets A2 = A;  // same pattern as A, new values (tiny diagonal: delayed pivots)
  for (size_t e = 0; e < A2.a.size(); ++e) A2.a[e] = A2.irn[e] == A2.icn[e] ? 1e-14 * rng.normal() : rng.normal();
  const std::vector<const Ma27Triplets*> seq = {&A, &B, &A, &C, &A2, &A, &C};
  auto run = [&](bool cache) {
    if (cache) unsetenv("DGCS_HSL_NO_CACHE");
    else setenv("DGCS_HSL_NO_CACHE", "1", 1);
    std::vector<std::vector<double>> out;
    for (const auto* T : seq) {
      Ma27Factor F = factorize(*T);
      std::vector<double> b(size_t(T->n));
      for (int i = 0; i < T->n; ++i) b[size_t(i)] = std::sin(1.0 + i);
      out.push_back(F.A);
      out.push_back(std::vector<double>(F.iw.begin(), F.iw.end()));
      out.push_back(std::vector<double>(F.ikeep.begin(), F.ikeep.end()));
      const std::vector<double> x = solve(*T, F, b);
      out.push_back(x);
      out.push_back({double(F.info[0]), double(F.info[1]), double(F.info[14])});
      if (F.info[0] == 0 && T != &A2) {
        EXPECT_LT(rel_residual(*T, x, b), 1e-10);
      }
    }
    unsetenv("DGCS_HSL_NO_CACHE");
    return out;
  };
  const auto with = run(true), without = run(false), again = run(true);
  ASSERT_EQ(with.size(), without.size());
  for (size_t k = 0; k < with.size(); ++k) {
    EXPECT_EQ(with[k], without[k]) << "item " << k % 5 << " of system " << k / 5;
    EXPECT_EQ(with[k], again[k]) << "item " << k % 5 << " of system " << k / 5;
  }
}
