// libdgcs_hsl.so: a thread-safe symmetric indefinite solver behind the MA27 entry points
// (ma27id_, ma27ad_, ma27bd_, ma27cd_) that Ipopt 3.11's run-time loader (LSL_loadHSL) calls with
// `linear_solver ma27`. Not HSL code: a small block LDL^T of our own (docs/solve-format.md).
//
// Method (P A P^T = L D L^T, inertia = the signs of D's eigenvalues, Sylvester):
//   ma27ad_ (pattern only): a minimum-degree elimination order on the pattern graph (exact fill,
//     bitsets), of 1x1 pivots and of 2x2 pivots {v, w} where v has the single neighbour w (Ipopt's
//     slack / inequality-row pairs). It stops when the minimum degree exceeds half of the
//     remaining nodes: those form the DENSE CORE. Order and pivot kinds go into IKEEP.
//   ma27bd_: the sparse pivots first (threshold tests: a 1x1 pivot a needs |a| >= u * max|col|,
//     u = max(CNTL(1), 0.01); a pair is taken as two 1x1 pivots when |a| >= 0.64 |b| and
//     |c - b^2/a| >= u * max|col w|, else as a 2x2 pivot when |det| >= 0.1 b^2). A pivot that
//     fails is DELAYED: its nodes move into the dense core (remembered in IKEEP for the next
//     factorizations) and the factorization restarts. Then LAPACK's Bunch-Kaufman dsytf2 on the
//     dense core. A zero pivot of the core makes the matrix singular: INFO(1) = 3, INFO(2) = rank
//     (MA27's warning, on which Ipopt regularizes).
//   ma27cd_: forward / block-diagonal / backward substitution; the core with dsytrs.
// Storage: the factor lives in the last n*n doubles of A (A's first NZ entries, the matrix
// values, are left untouched), the structure in IW. No shared state: every call works on its
// arguments, local scratch and a THREAD-LOCAL cache, so concurrent solves in one process are safe.
// The cache (SymbolicCache below) keeps, per thread, the last few sparsity patterns with their
// graph, their minimum-degree order (ma27ad_) and the block structure of the last pivot order
// ma27bd_ used: Ipopt calls ma27ad_ once per solve and ma27bd_ once or more per iteration, always
// with the same pattern for one problem shape, and both used to rebuild all of it every call.
// Everything cached is a deterministic function of its key (pattern; pattern + order), so the
// factors are bit-identical with and without it. DGCS_HSL_NO_CACHE=1 in the environment (looked up
// on every call) turns it off, for measuring what it buys (bench/bench_pool_waste.cpp).
// Sizes: ma27ad_ reports INFO(5) = NZ + n*n (LA) and INFO(6) (LIW); when ma27bd_ finds LA or LIW
// too small it returns INFO(1) = -4 or -3 with the needed size in INFO(2), as MA27 does (Ipopt
// enlarges the arrays and calls again).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

extern "C" {
void dsytf2_(const char* uplo, const int* n, double* a, const int* lda, int* ipiv, int* info, std::size_t);
void dsytrs_(const char* uplo, const int* n, const int* nrhs, const double* a, const int* lda, const int* ipiv,
             double* b, const int* ldb, int* info, std::size_t);
}

namespace {

constexpr int kMagic = 0x64676873;  // "dghs"
constexpr int kHeader = 10;
constexpr double kAlpha = 0.6404;   // Bunch-Kaufman's (1 + sqrt(17)) / 8
// IKEEP layout: [0, n) perm (position -> node), [n, 2n) kind per node, [2n] s = sparse positions.
enum Kind : int { kCore = 0, kOne = 1, kPairFirst = 2, kPairSecond = 3 };

// Symmetric pattern in CSR over nodes (0-based, no diagonal, no duplicates).
struct Graph {
  std::vector<int> ptr, idx;
};

Graph pattern(int n, int nz, const int* irn, const int* icn) {
  Graph g;
  g.ptr.assign(n + 1, 0);
  for (int e = 0; e < nz; ++e) {
    const int i = irn[e] - 1, j = icn[e] - 1;
    if (i < 0 || j < 0 || i >= n || j >= n || i == j) continue;
    ++g.ptr[i + 1];
    ++g.ptr[j + 1];
  }
  for (int i = 0; i < n; ++i) g.ptr[i + 1] += g.ptr[i];
  g.idx.resize(g.ptr[n]);
  std::vector<int> fill(g.ptr.begin(), g.ptr.end() - 1);
  for (int e = 0; e < nz; ++e) {
    const int i = irn[e] - 1, j = icn[e] - 1;
    if (i < 0 || j < 0 || i >= n || j >= n || i == j) continue;
    g.idx[fill[i]++] = j;
    g.idx[fill[j]++] = i;
  }
  return g;
}

// The structure of the sparse pivot blocks in position order: block b covers positions
// [bstart[b], bstart[b+1]); its column structure (positions after the block, ascending) is
// rows[cptr[b] .. cptr[b+1]). Elimination-tree merging: struct(b) = adj(b) beyond b united with
// struct(c) \ b of every child c (the block holding min struct(c)).
struct Symbolic {
  int s = 0;
  std::vector<int> bstart, cptr, rows;
};

Symbolic symbolic(int n, const Graph& g, const int* perm, const int* kind, int s) {
  Symbolic S;
  S.s = s;
  std::vector<int> pos(n);
  for (int k = 0; k < n; ++k) pos[perm[k]] = k;
  for (int k = 0; k < s;) {
    S.bstart.push_back(k);
    k += kind[perm[k]] == kPairFirst ? 2 : 1;
  }
  const int nb = int(S.bstart.size());
  S.bstart.push_back(s);
  std::vector<int> block_of(n, -1), head(nb, -1), next(nb, -1), mark(n, -1);
  for (int b = 0; b < nb; ++b)
    for (int k = S.bstart[b]; k < S.bstart[b + 1]; ++k) block_of[k] = b;
  S.cptr.assign(1, 0);
  for (int b = 0; b < nb; ++b) {
    const int last = S.bstart[b + 1] - 1;
    const int first = S.bstart[b];
    const size_t begin = S.rows.size();
    for (int k = first; k <= last; ++k) {
      const int v = perm[k];
      for (int t = g.ptr[v]; t < g.ptr[v + 1]; ++t) {
        const int p = pos[g.idx[t]];
        if (p > last && mark[p] != b) { mark[p] = b; S.rows.push_back(p); }
      }
    }
    for (int c = head[b]; c >= 0; c = next[c])
      for (int t = S.cptr[c]; t < S.cptr[c + 1]; ++t) {
        const int p = S.rows[t];
        if (p > last && mark[p] != b) { mark[p] = b; S.rows.push_back(p); }
      }
    std::sort(S.rows.begin() + long(begin), S.rows.end());
    S.cptr.push_back(int(S.rows.size()));
    if (S.rows.size() > begin) {
      const int parent_pos = S.rows[begin];
      if (parent_pos < s) {
        const int pb = block_of[parent_pos];
        next[b] = head[pb];
        head[pb] = b;
      }
    }
  }
  return S;
}

// Per-thread cache of the symbolic work, keyed by the exact pattern (n, nz, irn, icn); a few
// patterns (several problems in one worker), least recently used replaced.
struct PatternEntry {
  int n = -1, nz = -1;
  std::vector<int> irn, icn;
  Graph g;
  std::vector<int> order;   // ma27ad_'s IKEEP (2n + 1): the initial order, before any delay
  std::vector<int> sym_key; // the IKEEP that `sym` was built for (order after delays)
  Symbolic sym;
  bool has_order = false, has_sym = false;
  unsigned long long used = 0;
};

struct SymbolicCache {
  static constexpr int kEntries = 4;
  PatternEntry e[kEntries];
  unsigned long long clock = 0;
  long hits = 0, misses = 0;
  // The entry of this pattern (built when missing); nullptr when the cache is off
  // (DGCS_HSL_NO_CACHE set and not "0", looked up on every call).
  PatternEntry* find(int n, int nz, const int* irn, const int* icn) {
    const char* off = std::getenv("DGCS_HSL_NO_CACHE");
    if (off && *off && std::strcmp(off, "0") != 0) return nullptr;
    ++clock;
    PatternEntry* lru = &e[0];
    for (auto& x : e) {
      if (x.n == n && x.nz == nz && std::memcmp(x.irn.data(), irn, sizeof(int) * size_t(nz)) == 0 &&
          std::memcmp(x.icn.data(), icn, sizeof(int) * size_t(nz)) == 0) {
        x.used = clock;
        ++hits;
        return &x;
      }
      if (x.used < lru->used) lru = &x;
    }
    ++misses;
    PatternEntry& x = *lru;
    x = PatternEntry{};
    x.n = n;
    x.nz = nz;
    x.irn.assign(irn, irn + nz);
    x.icn.assign(icn, icn + nz);
    x.g = pattern(n, nz, irn, icn);
    x.used = clock;
    return &x;
  }
};

SymbolicCache& cache() {
  thread_local SymbolicCache c;
  return c;
}

// The block structure of the order in ikeep (perm, kind, s): the cached one when it was built
// for the same ikeep, else built (into the cache, or into `local` when the cache is off).
const Symbolic& symbolic_cached(PatternEntry* pe, int n, const Graph& g, const int* ikeep, Symbolic& local) {
  const size_t k = size_t(2 * n + 1);
  if (pe && pe->has_sym && std::memcmp(pe->sym_key.data(), ikeep, sizeof(int) * k) == 0) return pe->sym;
  Symbolic S = symbolic(n, g, ikeep, ikeep + n, ikeep[2 * n]);
  if (!pe) {
    local = std::move(S);
    return local;
  }
  pe->sym = std::move(S);
  pe->sym_key.assign(ikeep, ikeep + k);
  pe->has_sym = true;
  return pe->sym;
}

long liw_needed(int n, const Symbolic& S) {
  const long nb = long(S.bstart.size()) - 1;
  return kHeader + n + (nb + 1) + (nb + 1) + long(S.rows.size()) + n;
}

// Minimum-degree order with exact fill on bitsets; see the file comment.
void order(int n, const Graph& g, int* perm, int* kind, int* s_out) {
  const int W = (n + 63) / 64;
  std::vector<std::uint64_t> adj(size_t(n) * W, 0);
  auto row = [&](int v) { return adj.data() + size_t(v) * W; };
  for (int v = 0; v < n; ++v)
    for (int t = g.ptr[v]; t < g.ptr[v + 1]; ++t) row(v)[g.idx[t] / 64] |= std::uint64_t(1) << (g.idx[t] % 64);
  std::vector<int> deg(n);
  for (int v = 0; v < n; ++v) {
    int d = 0;
    for (int w = 0; w < W; ++w) d += __builtin_popcountll(row(v)[w]);
    deg[v] = d;
  }
  std::vector<char> alive(n, 1);
  int k = 0, remaining = n;
  auto neighbours = [&](int v, std::vector<int>& out) {
    out.clear();
    for (int w = 0; w < W; ++w)
      for (std::uint64_t m = row(v)[w]; m; m &= m - 1) out.push_back(w * 64 + __builtin_ctzll(m));
  };
  auto remove = [&](int v) {  // take v out of the graph, its neighbours become a clique
    std::vector<int> nb;
    neighbours(v, nb);
    for (int u : nb) {
      std::uint64_t* ru = row(u);
      for (int w = 0; w < W; ++w) ru[w] |= row(v)[w];
      ru[u / 64] &= ~(std::uint64_t(1) << (u % 64));
      ru[v / 64] &= ~(std::uint64_t(1) << (v % 64));
      int d = 0;
      for (int w = 0; w < W; ++w) d += __builtin_popcountll(ru[w]);
      deg[u] = d;
    }
    std::fill(row(v), row(v) + W, 0);
    alive[v] = 0;
    --remaining;
  };
  std::vector<int> nb;
  while (remaining > 0) {
    int v = -1;
    for (int u = 0; u < n; ++u)
      if (alive[u] && (v < 0 || deg[u] < deg[v])) v = u;
    if (2 * deg[v] > remaining) break;  // dense enough: the rest is the core
    if (deg[v] == 1) {
      neighbours(v, nb);
      const int w = nb[0];
      perm[k] = v; kind[v] = kPairFirst;
      perm[k + 1] = w; kind[w] = kPairSecond;
      k += 2;
      remove(v);
      remove(w);
    } else {
      perm[k++] = v;
      kind[v] = kOne;
      remove(v);
    }
  }
  *s_out = k;
  for (int u = 0; u < n; ++u)
    if (alive[u]) { perm[k++] = u; kind[u] = kCore; }
}

// Moves the block at positions [p, p + size) to the end of the order (into the core).
void delay(int n, int* perm, int* kind, int* s, int p, int size) {
  int moved[2] = {perm[p], size == 2 ? perm[p + 1] : -1};
  std::memmove(perm + p, perm + p + size, sizeof(int) * size_t(n - p - size));
  for (int t = 0; t < size; ++t) {
    perm[n - size + t] = moved[t];
    kind[moved[t]] = kCore;
  }
  *s -= size;
}

}  // namespace

extern "C" {

// MA27ID(ICNTL(30), CNTL(5)): MA27's defaults (only CNTL(1), the threshold u, is read here).
void ma27id_(int* icntl, double* cntl) {
  for (int i = 0; i < 30; ++i) icntl[i] = 0;
  icntl[0] = 6;
  icntl[1] = 6;
  icntl[3] = 2139062143;
  icntl[4] = 1;
  icntl[5] = 32639;
  icntl[6] = 32639;
  icntl[7] = 32639;
  icntl[8] = 16639;
  icntl[9] = 14;
  icntl[10] = 9;
  icntl[11] = 8;
  icntl[12] = 8;
  icntl[13] = 9;
  icntl[14] = 10;
  icntl[15] = 32639;
  icntl[16] = 32639;
  icntl[17] = 32639;
  icntl[18] = 32689;
  icntl[19] = 24;
  icntl[20] = 11;
  icntl[21] = 9;
  icntl[22] = 8;
  icntl[23] = 9;
  icntl[24] = 10;
  icntl[25] = 0;
  icntl[26] = 0;
  icntl[27] = 0;
  icntl[28] = 0;
  icntl[29] = 0;
  cntl[0] = 0.1;
  cntl[1] = 1.0;
  cntl[2] = 0.0;
  cntl[3] = 0.0;
  cntl[4] = 0.0;
}

// MA27AD(N, NZ, IRN, ICN, IW, LIW, IKEEP, IW1, NSTEPS, IFLAG, ICNTL, CNTL, INFO, OPS)
void ma27ad_(const int* N, const int* NZ, const int* irn, const int* icn, int* /*iw*/, const int* /*liw*/,
             int* ikeep, int* /*iw1*/, int* nsteps, int* /*iflag*/, const int* /*icntl*/, const double* /*cntl*/,
             int* info, double* ops) {
  const int n = *N, nz = *NZ;
  for (int i = 0; i < 20; ++i) info[i] = 0;
  *nsteps = 1;
  *ops = 0;
  if (n < 1) {
    info[0] = -1;
    info[1] = n;
    return;
  }
  if (nz < 0) {
    info[0] = -2;
    info[1] = nz;
    return;
  }
  PatternEntry* pe = cache().find(n, nz, irn, icn);
  Graph local;
  if (!pe) local = pattern(n, nz, irn, icn);
  const Graph& g = pe ? pe->g : local;
  if (pe && pe->has_order) {
    std::memcpy(ikeep, pe->order.data(), sizeof(int) * size_t(2 * n + 1));
  } else {
    int s = 0;
    order(n, g, ikeep, ikeep + n, &s);
    ikeep[2 * n] = s;
    if (pe) {
      pe->order.assign(ikeep, ikeep + 2 * n + 1);
      pe->has_order = true;
    }
  }
  const int s = ikeep[2 * n];
  Symbolic built;
  const Symbolic& S = symbolic_cached(pe, n, g, ikeep, built);
  const long la = long(nz) + long(n) * n;
  const long liw = liw_needed(n, S);
  info[4] = int(std::min<long>(la, 2147483647L));
  info[5] = int(std::min<long>(liw, 2147483647L));
  info[2] = info[4];
  info[3] = info[5];
  double flops = 0;
  for (size_t b = 0; b + 1 < S.cptr.size(); ++b) flops += std::pow(double(S.cptr[b + 1] - S.cptr[b]), 2);
  flops += std::pow(double(n - s), 3) / 3;
  *ops = flops;
}

// MA27BD(N, NZ, IRN, ICN, A, LA, IW, LIW, IKEEP, NSTEPS, MAXFRT, IW1, ICNTL, CNTL, INFO)
void ma27bd_(const int* N, const int* NZ, const int* irn, const int* icn, double* A, const int* LA, int* iw,
             const int* LIW, int* ikeep, const int* /*nsteps*/, int* maxfrt, int* /*iw1*/, const int* /*icntl*/,
             const double* cntl, int* info) {
  const int n = *N, nz = *NZ;
  for (int i = 0; i < 20; ++i) info[i] = 0;
  *maxfrt = n;
  const long la_need = long(nz) + long(n) * n;
  if (long(*LA) < la_need) {
    info[0] = -4;
    info[1] = int(std::min<long>(la_need, 2147483647L));
    return;
  }
  int* perm = ikeep;
  int* kind = ikeep + n;
  int& s = ikeep[2 * n];
  const double u = std::min(0.5, std::max(cntl[0], 0.01));
  PatternEntry* pe = cache().find(n, nz, irn, icn);
  Graph local;
  if (!pe) local = pattern(n, nz, irn, icn);
  const Graph& g = pe ? pe->g : local;
  const size_t ld = size_t(n);
  double* F = A + (*LA - long(n) * n);  // column-major, lower triangle, positions in pivot order
  std::vector<int> pos(n);
  std::vector<double> t1, t2, l1, l2;
  for (int restart = 0;; ++restart) {
    Symbolic built;
    const Symbolic& S = symbolic_cached(pe, n, g, ikeep, built);
    const long liw_need = liw_needed(n, S);
    if (long(*LIW) < liw_need) {
      info[0] = -3;
      info[1] = int(std::min<long>(liw_need, 2147483647L));
      return;
    }
    for (int k = 0; k < n; ++k) pos[perm[k]] = k;
    const int nb = int(S.bstart.size()) - 1;
    // Zero the factor's pattern, then scatter A (duplicates summed).
    for (int b = 0; b < nb; ++b)
      for (int k = S.bstart[b]; k < S.bstart[b + 1]; ++k) {
        for (int k2 = k; k2 < S.bstart[b + 1]; ++k2) F[k2 + k * ld] = 0;
        for (int t = S.cptr[b]; t < S.cptr[b + 1]; ++t) F[S.rows[t] + k * ld] = 0;
      }
    for (int c = s; c < n; ++c) std::fill(F + c + c * ld, F + n + c * ld, 0.0);
    for (int e = 0; e < nz; ++e) {
      const int i = irn[e] - 1, j = icn[e] - 1;
      if (i < 0 || j < 0 || i >= n || j >= n) continue;
      const int pi = pos[i], pj = pos[j];
      F[std::max(pi, pj) + std::min(pi, pj) * ld] += A[e];
    }
    int neg = 0, failed_at = -1, failed_size = 0;
    for (int b = 0; b < nb && failed_at < 0; ++b) {
      const int k = S.bstart[b], size = S.bstart[b + 1] - k;
      const int* J = S.rows.data() + S.cptr[b];
      const int m = S.cptr[b + 1] - S.cptr[b];
      if (size == 1) {
        const double a = F[k + k * ld];
        double lam = 0;
        for (int t = 0; t < m; ++t) lam = std::max(lam, std::fabs(F[J[t] + k * ld]));
        if (!(a != 0 && std::fabs(a) >= u * lam) || !std::isfinite(a)) { failed_at = k; failed_size = 1; break; }
        const double ia = 1 / a;
        t1.resize(m);
        l1.resize(m);
        for (int t = 0; t < m; ++t) { t1[t] = F[J[t] + k * ld]; l1[t] = t1[t] * ia; }
        for (int jj = 0; jj < m; ++jj) {
          double* col = F + J[jj] * ld;
          const double tj = t1[jj];
          for (int ii = jj; ii < m; ++ii) col[J[ii]] -= l1[ii] * tj;
        }
        for (int t = 0; t < m; ++t) F[J[t] + k * ld] = l1[t];
        F[k + k * ld] = ia;
        neg += a < 0;
      } else {
        const double a = F[k + k * ld], b2 = F[k + 1 + k * ld], c = F[k + 1 + (k + 1) * ld];
        double lam = std::fabs(b2), sig = std::fabs(b2);
        for (int t = 0; t < m; ++t) {
          lam = std::max(lam, std::fabs(F[J[t] + k * ld]));
          sig = std::max(sig, std::fabs(F[J[t] + (k + 1) * ld]));
        }
        double det = 0;
        int negb = 0;
        bool ok = false;
        if (std::fabs(a) >= kAlpha * lam && a != 0) {  // two 1x1 pivots: a, then c - b^2/a
          const double cp = c - b2 * b2 / a;
          double lamw = 0;
          for (int t = 0; t < m; ++t)
            lamw = std::max(lamw, std::fabs(F[J[t] + (k + 1) * ld] - F[J[t] + k * ld] * b2 / a));
          if (cp != 0 && std::fabs(cp) >= u * lamw) {
            ok = true;
            det = a * cp;
            negb = (a < 0) + (cp < 0);
          }
        } else {
          det = a * c - b2 * b2;
          if (std::fabs(det) >= 0.1 * b2 * b2 && b2 != 0) {
            ok = true;
            negb = det < 0 ? 1 : (a + c < 0 ? 2 : 0);
          }
        }
        if (!ok || !std::isfinite(det)) { failed_at = k; failed_size = 2; break; }
        const double ivv = c / det, iwv = -b2 / det, iww = a / det;
        t1.resize(m); t2.resize(m); l1.resize(m); l2.resize(m);
        for (int t = 0; t < m; ++t) {
          t1[t] = F[J[t] + k * ld];
          t2[t] = F[J[t] + (k + 1) * ld];
          l1[t] = t1[t] * ivv + t2[t] * iwv;
          l2[t] = t1[t] * iwv + t2[t] * iww;
        }
        for (int jj = 0; jj < m; ++jj) {
          double* col = F + J[jj] * ld;
          const double aj = t1[jj], bj = t2[jj];
          for (int ii = jj; ii < m; ++ii) col[J[ii]] -= l1[ii] * aj + l2[ii] * bj;
        }
        for (int t = 0; t < m; ++t) { F[J[t] + k * ld] = l1[t]; F[J[t] + (k + 1) * ld] = l2[t]; }
        F[k + k * ld] = ivv;
        F[k + 1 + k * ld] = iwv;
        F[k + 1 + (k + 1) * ld] = iww;
        neg += negb;
      }
    }
    if (failed_at >= 0) {
      if (restart < 16) delay(n, perm, kind, &s, failed_at, failed_size);
      else {  // many delays: everything from here on into the core
        for (int p = failed_at; p < s; ++p) kind[perm[p]] = kCore;
        s = failed_at;
      }
      continue;
    }
    // The dense core: Bunch-Kaufman.
    const int nc = n - s;
    int* hdr = iw;
    int* ipiv = iw + kHeader + n + 2 * (nb + 1) + int(S.rows.size());
    int rank = n;
    if (nc > 0) {
      int lapack_info = 0;
      const int lda = n;
      dsytf2_("L", &nc, F + s + s * ld, &lda, ipiv, &lapack_info, 1);
      if (lapack_info < 0) { info[0] = -99; return; }
      const double* D = F + s + s * ld;
      for (int i = 0; i < nc;) {
        if (ipiv[i] > 0) {
          const double d = D[i + i * ld];
          if (d == 0 || !std::isfinite(d)) --rank;
          else neg += d < 0;
          ++i;
        } else {  // 2x2 block [a b; b c]
          const double a = D[i + i * ld], b2 = D[i + 1 + i * ld], c = D[i + 1 + (i + 1) * ld];
          const double det = a * c - b2 * b2;
          if (det == 0 || !std::isfinite(det)) { rank -= 1; neg += (a + c < 0); }
          else if (det < 0) neg += 1;
          else neg += (a + c < 0) ? 2 : 0;
          i += 2;
        }
      }
    }
    // The structure for ma27cd_.
    hdr[0] = kMagic;
    hdr[1] = n;
    hdr[2] = s;
    hdr[3] = nb;
    hdr[4] = int(S.rows.size());
    std::memcpy(iw + kHeader, perm, sizeof(int) * size_t(n));
    std::memcpy(iw + kHeader + n, S.bstart.data(), sizeof(int) * size_t(nb + 1));
    std::memcpy(iw + kHeader + n + nb + 1, S.cptr.data(), sizeof(int) * size_t(nb + 1));
    std::memcpy(iw + kHeader + n + 2 * (nb + 1), S.rows.data(), sizeof(int) * S.rows.size());
    info[14] = neg;      // INFO(15): negative eigenvalues
    info[13] = 0;        // INFO(14): 2x2 pivots (not counted)
    if (rank < n) {
      info[0] = 3;       // MA27's warning: singular, INFO(2) = rank
      info[1] = rank;
    }
    return;
  }
}

// MA27CD(N, A, LA, IW, LIW, W, MAXFRT, RHS, IW1, NSTEPS, ICNTL, CNTL): solves in place.
void ma27cd_(const int* N, const double* A, const int* LA, const int* iw, const int* /*liw*/, double* W,
             const int* /*maxfrt*/, double* rhs, int* /*iw1*/, const int* /*nsteps*/, const int* /*icntl*/,
             const double* /*cntl*/) {
  const int n = *N;
  if (iw[0] != kMagic || iw[1] != n) return;
  const int s = iw[2], nb = iw[3], nrows = iw[4];
  const int* perm = iw + kHeader;
  const int* bstart = perm + n;
  const int* cptr = bstart + nb + 1;
  const int* rows = cptr + nb + 1;
  const int* ipiv = rows + nrows;
  const size_t ld = size_t(n);
  const double* F = A + (*LA - long(n) * n);
  double* y = W;  // MAXFRT = n
  for (int k = 0; k < n; ++k) y[k] = rhs[perm[k]];
  for (int b = 0; b < nb; ++b) {
    const int k = bstart[b], size = bstart[b + 1] - k;
    const double yk = y[k], yk1 = size == 2 ? y[k + 1] : 0;
    for (int t = cptr[b]; t < cptr[b + 1]; ++t) {
      const int j = rows[t];
      y[j] -= F[j + k * ld] * yk + (size == 2 ? F[j + (k + 1) * ld] * yk1 : 0);
    }
    if (size == 1) y[k] = F[k + k * ld] * yk;
    else {
      y[k] = F[k + k * ld] * yk + F[k + 1 + k * ld] * yk1;
      y[k + 1] = F[k + 1 + k * ld] * yk + F[k + 1 + (k + 1) * ld] * yk1;
    }
  }
  const int nc = n - s;
  if (nc > 0) {
    int lapack_info = 0;
    const int one = 1, lda = n;
    dsytrs_("L", &nc, &one, F + s + s * ld, &lda, ipiv, y + s, &nc, &lapack_info, 1);
  }
  for (int b = nb - 1; b >= 0; --b) {
    const int k = bstart[b], size = bstart[b + 1] - k;
    double s0 = 0, s1 = 0;
    for (int t = cptr[b]; t < cptr[b + 1]; ++t) {
      const int j = rows[t];
      s0 += F[j + k * ld] * y[j];
      if (size == 2) s1 += F[j + (k + 1) * ld] * y[j];
    }
    y[k] -= s0;
    if (size == 2) y[k + 1] -= s1;
  }
  for (int k = 0; k < n; ++k) rhs[perm[k]] = y[k];
}

}  // extern "C"
