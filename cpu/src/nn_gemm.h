// Register-tiled float matrix products for the convolutions (nn_ops.cpp), each output element
// summed in exactly the order of the plain loops in nn_ops.cpp (so the bits are those loops'
// bits, for any tiling, thread count and vector width):
//   gemm_acc:   C(i, j) += A(i, 0) B(0, j), then += A(i, 1) B(1, j), ... (p ascending, one chain
//               starting from C's value); A(i, p) = a[i * a_rs + p * a_cs], B row-major (ldb), C (ldc).
//   dot_rows4:  D[o][r] += (s0 + s1) + (s2 + s3), s_j = sum_{k = j mod 4} (k ascending) x[o][k] y[r][k],
//               the tail k >= 4 floor(n / 4) added to s0 last.
// No FMA anywhere (a product and a sum are rounded separately, as in the loops); the AVX and
// AVX-512 kernels (chosen at run time: the widest the CPU has, DGCS_NN_SIMD=sse|avx for a
// narrower one) only widen the vectors, which changes no element's order.
#pragma once

#include <cstddef>

namespace dgcs::cpu::nn::detail {

void gemm_acc(int m, int n, int k, const float* a, std::ptrdiff_t a_rs, std::ptrdiff_t a_cs, const float* b, std::size_t ldb, float* c,
              std::size_t ldc);

// x: rows o in [0, mo) of length n (stride ldx); y: rows r in [0, nr) (stride ldy); D: mo x nr (ldd).
void dot_rows4(int mo, int nr, std::size_t n, const float* x, std::size_t ldx, const float* y, std::size_t ldy, float* d, std::size_t ldd);

}  // namespace dgcs::cpu::nn::detail
