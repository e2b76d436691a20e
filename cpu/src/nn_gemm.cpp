#include "nn_gemm.h"

#include <cstdlib>
#include <cstring>
#include <type_traits>

#include <immintrin.h>

// The 8-lane vectors live inside the always-inline kernels only (never passed between functions).
#pragma GCC diagnostic ignored "-Wpsabi"
// GCC 12's _mm512_broadcast_f32x4 passes _mm512_undefined_ps() as its (fully masked-in) source.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

// Vector types of GCC/Clang (element-wise + and *: lane i is the scalar loop's operation on its
// element, rounded the same way). Loads and stores through memcpy (unaligned).
typedef float dgcs_v4f __attribute__((vector_size(16)));
typedef float dgcs_v8f __attribute__((vector_size(32)));
typedef float dgcs_v16f __attribute__((vector_size(64)));

namespace dgcs::cpu::nn::detail {

namespace {

#define DGCS_INLINE inline __attribute__((always_inline))

template <class V>
DGCS_INLINE V load(const float* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <class V>
DGCS_INLINE void store(float* p, const V& v) {
  std::memcpy(p, &v, sizeof v);
}

// C(i0 .. i0 + MR, j0 .. j0 + NV * L) of gemm_acc: MR x NV accumulators of L lanes (V), p ascending.
template <class V, int MR, int NV>
DGCS_INLINE void gemm_tile(int k, const float* a, std::ptrdiff_t a_rs, std::ptrdiff_t a_cs, const float* b, std::size_t ldb, float* c,
                           std::size_t ldc) {
  constexpr int L = int(sizeof(V) / sizeof(float));
  V acc[MR][NV];
  for (int i = 0; i < MR; ++i)
    for (int v = 0; v < NV; ++v) acc[i][v] = load<V>(c + std::size_t(i) * ldc + L * v);
  for (int p = 0; p < k; ++p) {
    const float* bp = b + std::size_t(p) * ldb;
    V bv[NV];
    for (int v = 0; v < NV; ++v) bv[v] = load<V>(bp + L * v);
    const float* ap = a + std::ptrdiff_t(p) * a_cs;
    for (int i = 0; i < MR; ++i) {
      const float av = ap[std::ptrdiff_t(i) * a_rs];
      for (int v = 0; v < NV; ++v) acc[i][v] += av * bv[v];
    }
  }
  for (int i = 0; i < MR; ++i)
    for (int v = 0; v < NV; ++v) store(c + std::size_t(i) * ldc + L * v, acc[i][v]);
}

template <class V, int NV>
DGCS_INLINE void gemm_cols(int m, int k, const float* a, std::ptrdiff_t a_rs, std::ptrdiff_t a_cs, const float* b, std::size_t ldb, float* c,
                           std::size_t ldc) {
  int i = 0;
  for (; i + 4 <= m; i += 4) gemm_tile<V, 4, NV>(k, a + std::ptrdiff_t(i) * a_rs, a_rs, a_cs, b, ldb, c + std::size_t(i) * ldc, ldc);
  for (; i < m; ++i) gemm_tile<V, 1, NV>(k, a + std::ptrdiff_t(i) * a_rs, a_rs, a_cs, b, ldb, c + std::size_t(i) * ldc, ldc);
}

// Tiles of 4 rows x 2 vectors (8 accumulators of 16 registers): 4 x 16 columns with AVX (V = 8
// lanes), 4 x 8 with SSE (4 lanes); with AVX-512 (32 registers) first 4 x 4 vectors of 16 lanes
// (NVMAX = 4: 4 x 64 columns, 16 accumulators); then 4 x 1 vector; then (Tail:
// the next narrower vector type, or none) the rest through the narrower kernel; then one column
// at a time. Every width runs each element's chain in the same order: the same bits.
template <class V, class Tail = void, int NVMAX = 2>
DGCS_INLINE void gemm_acc_impl(int m, int n, int k, const float* a, std::ptrdiff_t a_rs, std::ptrdiff_t a_cs, const float* b,
                               std::size_t ldb, float* c, std::size_t ldc) {
  constexpr int L = int(sizeof(V) / sizeof(float));
  int j = 0;
  if constexpr (NVMAX > 2)
    for (; j + NVMAX * L <= n; j += NVMAX * L) gemm_cols<V, NVMAX>(m, k, a, a_rs, a_cs, b + j, ldb, c + j, ldc);
  for (; j + 2 * L <= n; j += 2 * L) gemm_cols<V, 2>(m, k, a, a_rs, a_cs, b + j, ldb, c + j, ldc);
  for (; j + L <= n; j += L) gemm_cols<V, 1>(m, k, a, a_rs, a_cs, b + j, ldb, c + j, ldc);
  if constexpr (!std::is_void<Tail>::value) {
    constexpr int LT = int(sizeof(Tail) / sizeof(float));
    for (; j + LT <= n; j += LT) gemm_cols<Tail, 1>(m, k, a, a_rs, a_cs, b + j, ldb, c + j, ldc);
  }
  for (; j < n; ++j)  // the last < L columns: the same chains, one element at a time
    for (int i = 0; i < m; ++i) {
      float s = c[std::size_t(i) * ldc + j];
      for (int p = 0; p < k; ++p) s += a[std::ptrdiff_t(i) * a_rs + std::ptrdiff_t(p) * a_cs] * b[std::size_t(p) * ldb + j];
      c[std::size_t(i) * ldc + j] = s;
    }
}

// D(o0 .. o0 + MO, r0 .. r0 + MR) of dot_rows4: one 4-lane accumulator per element, lane j = s_j.
template <int MO, int MR>
DGCS_INLINE void dot_tile(std::size_t n, const float* x, std::size_t ldx, const float* y, std::size_t ldy, float* d, std::size_t ldd) {
  dgcs_v4f acc[MO][MR];
  for (int a = 0; a < MO; ++a)
    for (int r = 0; r < MR; ++r) acc[a][r] = dgcs_v4f{0.f, 0.f, 0.f, 0.f};
  std::size_t k = 0;
  for (; k + 4 <= n; k += 4) {
    dgcs_v4f xv[MO], yv[MR];
    for (int a = 0; a < MO; ++a) xv[a] = load<dgcs_v4f>(x + a * ldx + k);
    for (int r = 0; r < MR; ++r) yv[r] = load<dgcs_v4f>(y + r * ldy + k);
    for (int a = 0; a < MO; ++a)
      for (int r = 0; r < MR; ++r) acc[a][r] += xv[a] * yv[r];
  }
  for (int a = 0; a < MO; ++a)
    for (int r = 0; r < MR; ++r) {
      float s0 = acc[a][r][0];
      const float s1 = acc[a][r][1], s2 = acc[a][r][2], s3 = acc[a][r][3];
      for (std::size_t t = k; t < n; ++t) s0 += x[a * ldx + t] * y[r * ldy + t];
      d[a * ldd + r] += (s0 + s1) + (s2 + s3);
    }
}

template <int MO>
DGCS_INLINE void dot_rows(int nr, std::size_t n, const float* x, std::size_t ldx, const float* y, std::size_t ldy, float* d, std::size_t ldd) {
  int r = 0;
  for (; r + 4 <= nr; r += 4) dot_tile<MO, 4>(n, x, ldx, y + r * ldy, ldy, d + r, ldd);
  for (; r < nr; ++r) dot_tile<MO, 1>(n, x, ldx, y + r * ldy, ldy, d + r, ldd);
}

DGCS_INLINE void dot_rows4_impl(int mo, int nr, std::size_t n, const float* x, std::size_t ldx, const float* y, std::size_t ldy, float* d,
                                std::size_t ldd) {
  int o = 0;
  for (; o + 2 <= mo; o += 2) dot_rows<2>(nr, n, x + o * ldx, ldx, y, ldy, d + o * ldd, ldd);
  for (; o < mo; ++o) dot_rows<1>(nr, n, x + o * ldx, ldx, y, ldy, d + o * ldd, ldd);
}

__attribute__((target("avx512f"))) void gemm_acc_avx512(int m, int n, int k, const float* a, std::ptrdiff_t a_rs,
                                                        std::ptrdiff_t a_cs, const float* b, std::size_t ldb, float* c, std::size_t ldc) {
  gemm_acc_impl<dgcs_v16f, dgcs_v8f, 4>(m, n, k, a, a_rs, a_cs, b, ldb, c, ldc);
}
__attribute__((target("avx"))) void gemm_acc_avx(int m, int n, int k, const float* a, std::ptrdiff_t a_rs, std::ptrdiff_t a_cs,
                                                 const float* b, std::size_t ldb, float* c, std::size_t ldc) {
  gemm_acc_impl<dgcs_v8f>(m, n, k, a, a_rs, a_cs, b, ldb, c, ldc);
}
void gemm_acc_sse(int m, int n, int k, const float* a, std::ptrdiff_t a_rs, std::ptrdiff_t a_cs, const float* b, std::size_t ldb, float* c,
                  std::size_t ldc) {
  gemm_acc_impl<dgcs_v4f>(m, n, k, a, a_rs, a_cs, b, ldb, c, ldc);
}
// dot_rows4 with 256-bit registers: one register holds the four partial sums of two elements
// (x rows o and o + 1 against y row r: [x_o | x_o+1] times [y_r | y_r]), the same lanes' operations
// as dot_tile. Tiles of 4 x rows by 4 y rows (8 accumulators); the rest through dot_tile.
__attribute__((target("avx"))) inline void dot_tile_avx44(std::size_t n, const float* x, std::size_t ldx, const float* y, std::size_t ldy,
                                                          float* d, std::size_t ldd) {
  __m256 acc[2][4];
  for (auto& row : acc)
    for (__m256& a : row) a = _mm256_setzero_ps();
  std::size_t k = 0;
  for (; k + 4 <= n; k += 4) {
    const __m256 x01 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(x + k)), _mm_loadu_ps(x + ldx + k), 1);
    const __m256 x23 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(x + 2 * ldx + k)), _mm_loadu_ps(x + 3 * ldx + k), 1);
    for (int r = 0; r < 4; ++r) {
      const __m256 yr = _mm256_broadcast_ps(reinterpret_cast<const __m128*>(y + r * ldy + k));
      acc[0][r] = _mm256_add_ps(acc[0][r], _mm256_mul_ps(x01, yr));
      acc[1][r] = _mm256_add_ps(acc[1][r], _mm256_mul_ps(x23, yr));
    }
  }
  for (int h = 0; h < 2; ++h)
    for (int r = 0; r < 4; ++r) {
      alignas(32) float s[8];
      _mm256_store_ps(s, acc[h][r]);
      for (int e = 0; e < 2; ++e) {
        const int a = 2 * h + e;
        float s0 = s[4 * e];
        for (std::size_t t = k; t < n; ++t) s0 += x[a * ldx + t] * y[r * ldy + t];
        d[a * ldd + r] += (s0 + s[4 * e + 1]) + (s[4 * e + 2] + s[4 * e + 3]);
      }
    }
}

// Four x rows against the y rows r0 .. nr - 1: 4 x 4 tiles, then one y row at a time.
__attribute__((target("avx"))) DGCS_INLINE void dot_4rows_avx(int r0, int nr, std::size_t n, const float* x, std::size_t ldx,
                                                              const float* y, std::size_t ldy, float* d, std::size_t ldd) {
  int r = r0;
  for (; r + 4 <= nr; r += 4) dot_tile_avx44(n, x, ldx, y + r * ldy, ldy, d + r, ldd);
  for (; r < nr; ++r) {
    dot_tile<2, 1>(n, x, ldx, y + r * ldy, ldy, d + r, ldd);
    dot_tile<2, 1>(n, x + 2 * ldx, ldx, y + r * ldy, ldy, d + 2 * ldd + r, ldd);
  }
}

__attribute__((target("avx"))) void dot_rows4_avx(int mo, int nr, std::size_t n, const float* x, std::size_t ldx, const float* y,
                                                  std::size_t ldy, float* d, std::size_t ldd) {
  int o = 0;
  for (; o + 4 <= mo; o += 4) dot_4rows_avx(0, nr, n, x + o * ldx, ldx, y, ldy, d + o * ldd, ldd);
  dot_rows4_impl(mo - o, nr, n, x + o * ldx, ldx, y, ldy, d + o * ldd, ldd);
}
// dot_rows4 with 512-bit registers: one register holds the four partial sums of four elements
// (x rows o .. o + 3 against y row r: [x_o | x_o+1 | x_o+2 | x_o+3] times [y_r | y_r | y_r | y_r]),
// the same lanes' operations as dot_tile. Tiles of 4 XR x rows by 8 y rows (8 XR accumulators).
template <int XR>
__attribute__((target("avx512f"))) inline void dot_tile_avx512(std::size_t n, const float* x, std::size_t ldx, const float* y,
                                                               std::size_t ldy, float* d, std::size_t ldd) {
  __m512 acc[XR][8];
  for (auto& row : acc)
    for (__m512& a : row) a = _mm512_setzero_ps();
  std::size_t k = 0;
  for (; k + 4 <= n; k += 4) {
    __m512 xv[XR];
    for (int h = 0; h < XR; ++h) {
      const float* xh = x + 4 * h * ldx + k;
      xv[h] = _mm512_zextps128_ps512(_mm_loadu_ps(xh));
      xv[h] = _mm512_insertf32x4(xv[h], _mm_loadu_ps(xh + ldx), 1);
      xv[h] = _mm512_insertf32x4(xv[h], _mm_loadu_ps(xh + 2 * ldx), 2);
      xv[h] = _mm512_insertf32x4(xv[h], _mm_loadu_ps(xh + 3 * ldx), 3);
    }
    for (int r = 0; r < 8; ++r) {
      const __m512 yr = _mm512_broadcast_f32x4(_mm_loadu_ps(y + r * ldy + k));
      for (int h = 0; h < XR; ++h) acc[h][r] = _mm512_add_ps(acc[h][r], _mm512_mul_ps(xv[h], yr));
    }
  }
  for (int h = 0; h < XR; ++h)
    for (int r = 0; r < 8; ++r) {
      alignas(64) float s[16];
      _mm512_store_ps(s, acc[h][r]);
      for (int e = 0; e < 4; ++e) {
        const int a = 4 * h + e;
        float s0 = s[4 * e];
        for (std::size_t t = k; t < n; ++t) s0 += x[a * ldx + t] * y[r * ldy + t];
        d[a * ldd + r] += (s0 + s[4 * e + 1]) + (s[4 * e + 2] + s[4 * e + 3]);
      }
    }
}

// The y rows past the last 8 through dot_4rows_avx, the x rows past the last 4 through
// dot_rows4_impl (dot_rows4_avx's tiles and order exactly).
__attribute__((target("avx512f"))) void dot_rows4_avx512(int mo, int nr, std::size_t n, const float* x, std::size_t ldx, const float* y,
                                                         std::size_t ldy, float* d, std::size_t ldd) {
  int o = 0;
  for (; o + 8 <= mo; o += 8) {
    int r = 0;
    for (; r + 8 <= nr; r += 8) dot_tile_avx512<2>(n, x + o * ldx, ldx, y + r * ldy, ldy, d + o * ldd + r, ldd);
    dot_4rows_avx(r, nr, n, x + o * ldx, ldx, y, ldy, d + o * ldd, ldd);
    dot_4rows_avx(r, nr, n, x + (o + 4) * ldx, ldx, y, ldy, d + (o + 4) * ldd, ldd);
  }
  for (; o + 4 <= mo; o += 4) {
    int r = 0;
    for (; r + 8 <= nr; r += 8) dot_tile_avx512<1>(n, x + o * ldx, ldx, y + r * ldy, ldy, d + o * ldd + r, ldd);
    dot_4rows_avx(r, nr, n, x + o * ldx, ldx, y, ldy, d + o * ldd, ldd);
  }
  dot_rows4_impl(mo - o, nr, n, x + o * ldx, ldx, y, ldy, d + o * ldd, ldd);
}
void dot_rows4_sse(int mo, int nr, std::size_t n, const float* x, std::size_t ldx, const float* y, std::size_t ldy, float* d,
                   std::size_t ldd) {
  dot_rows4_impl(mo, nr, n, x, ldx, y, ldy, d, ldd);
}

// The widest of AVX-512, AVX, SSE that the CPU and the OS have, unless DGCS_NN_SIMD=sse or avx
// asks for a narrower one (the same bits whichever).
enum class Simd { kSse, kAvx, kAvx512 };
Simd simd() {
  static const Simd level = [] {
    __builtin_cpu_init();
    const char* e = std::getenv("DGCS_NN_SIMD");
    const Simd most = __builtin_cpu_supports("avx512f") ? Simd::kAvx512 : __builtin_cpu_supports("avx") ? Simd::kAvx : Simd::kSse;
    if (e && std::strcmp(e, "sse") == 0) return Simd::kSse;
    if (e && std::strcmp(e, "avx") == 0 && most != Simd::kSse) return Simd::kAvx;
    return most;
  }();
  return level;
}

}  // namespace

void gemm_acc(int m, int n, int k, const float* a, std::ptrdiff_t a_rs, std::ptrdiff_t a_cs, const float* b, std::size_t ldb, float* c,
              std::size_t ldc) {
  if (m <= 0 || n <= 0 || k <= 0) return;
  const Simd level = simd();
  if (level == Simd::kAvx512)
    gemm_acc_avx512(m, n, k, a, a_rs, a_cs, b, ldb, c, ldc);
  else if (level == Simd::kAvx)
    gemm_acc_avx(m, n, k, a, a_rs, a_cs, b, ldb, c, ldc);
  else
    gemm_acc_sse(m, n, k, a, a_rs, a_cs, b, ldb, c, ldc);
}

void dot_rows4(int mo, int nr, std::size_t n, const float* x, std::size_t ldx, const float* y, std::size_t ldy, float* d, std::size_t ldd) {
  if (mo <= 0 || nr <= 0) return;
  const Simd level = simd();
  if (level == Simd::kAvx512)
    dot_rows4_avx512(mo, nr, n, x, ldx, y, ldy, d, ldd);
  else if (level == Simd::kAvx)
    dot_rows4_avx(mo, nr, n, x, ldx, y, ldy, d, ldd);
  else
    dot_rows4_sse(mo, nr, n, x, ldx, y, ldy, d, ldd);
}

}  // namespace dgcs::cpu::nn::detail
