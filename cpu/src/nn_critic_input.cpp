// The critic's input form on the CPU (dgcs/nn/model.h CriticInput; docs/nn.md, "What the critic
// sees"): c = enc(x) row by row, and its backward.
#include <algorithm>
#include <cmath>

#include "dgcs/cpu/nn_ops.h"
#include "dgcs/error.h"

namespace dgcs::cpu::nn {

using dgcs::nn::InputKind;
using dgcs::nn::InputSegment;

template <class T>
void critic_input_forward(const dgcs::nn::CriticInput& enc, int n, const T* x, int batch, T* c) {
  if (enc.identity()) {
    std::copy(x, x + std::int64_t(batch) * n, c);
    return;
  }
  const int cd = dgcs::nn::critic_input_dim(enc, n);
  for (int b = 0; b < batch; ++b) {
    const T* xr = x + std::int64_t(b) * n;
    T* cr = c + std::int64_t(b) * cd;
    int o = 0;
    for (const InputSegment& s : enc.segments) {
      const T* xs = xr + s.offset;
      switch (s.kind) {
        case InputKind::kAffine:
          for (int i = 0; i < s.size; ++i) cr[o + i] = (xs[i] - T(s.a[std::size_t(i)])) / T(s.b[std::size_t(i)]);
          break;
        case InputKind::kRotation: {
          const T w = xs[0], qx = xs[1], qy = xs[2], qz = xs[3];
          cr[o + 0] = T(1) - T(2) * (qy * qy + qz * qz);
          cr[o + 1] = T(2) * (qx * qy + w * qz);
          cr[o + 2] = T(2) * (qx * qz - w * qy);
          cr[o + 3] = T(2) * (qx * qy - w * qz);
          cr[o + 4] = T(1) - T(2) * (qx * qx + qz * qz);
          cr[o + 5] = T(2) * (qy * qz + w * qx);
          break;
        }
        case InputKind::kAngle: {
          const T d = xs[0] - T(s.a[0]);
          cr[o + 0] = std::cos(d);
          cr[o + 1] = std::sin(d);
          break;
        }
      }
      o += dgcs::nn::input_kind_out_size(s.kind, s.size);
    }
  }
}

template <class T>
void critic_input_backward(const dgcs::nn::CriticInput& enc, int n, const T* x, int batch, const T* dc, T* dx) {
  if (enc.identity()) {
    std::copy(dc, dc + std::int64_t(batch) * n, dx);
    return;
  }
  const int cd = dgcs::nn::critic_input_dim(enc, n);
  for (int b = 0; b < batch; ++b) {
    const T* xr = x + std::int64_t(b) * n;
    const T* g = dc + std::int64_t(b) * cd;
    T* d = dx + std::int64_t(b) * n;
    int o = 0;
    for (const InputSegment& s : enc.segments) {
      const T* xs = xr + s.offset;
      T* ds = d + s.offset;
      const T* gs = g + o;
      switch (s.kind) {
        case InputKind::kAffine:
          for (int i = 0; i < s.size; ++i) ds[i] = gs[i] / T(s.b[std::size_t(i)]);
          break;
        case InputKind::kRotation: {
          const T w = xs[0], qx = xs[1], qy = xs[2], qz = xs[3];
          // c0 = 1 - 2(y^2 + z^2), c1 = 2(xy + wz), c2 = 2(xz - wy), c3 = 2(xy - wz), c4 = 1 - 2(x^2 + z^2), c5 = 2(yz + wx)
          ds[0] = T(2) * (gs[1] * qz - gs[2] * qy - gs[3] * qz + gs[5] * qx);
          ds[1] = T(2) * (gs[1] * qy + gs[2] * qz + gs[3] * qy - T(2) * gs[4] * qx + gs[5] * w);
          ds[2] = T(2) * (-T(2) * gs[0] * qy + gs[1] * qx - gs[2] * w + gs[3] * qx + gs[5] * qz);
          ds[3] = T(2) * (-T(2) * gs[0] * qz + gs[1] * w + gs[2] * qx - gs[3] * w - T(2) * gs[4] * qz + gs[5] * qy);
          break;
        }
        case InputKind::kAngle: {
          const T t = xs[0] - T(s.a[0]);
          ds[0] = -std::sin(t) * gs[0] + std::cos(t) * gs[1];
          break;
        }
      }
      o += dgcs::nn::input_kind_out_size(s.kind, s.size);
    }
  }
}

template void critic_input_forward<float>(const dgcs::nn::CriticInput&, int, const float*, int, float*);
template void critic_input_forward<double>(const dgcs::nn::CriticInput&, int, const double*, int, double*);
template void critic_input_backward<float>(const dgcs::nn::CriticInput&, int, const float*, int, const float*, float*);
template void critic_input_backward<double>(const dgcs::nn::CriticInput&, int, const double*, int, const double*, double*);

}  // namespace dgcs::cpu::nn
