// The reference ops' threads and register-blocked kernels change the speed, not a bit:
// (1) every op is bit-identical to the plain serial loops it replaced (kept below as the
//     reference, verbatim from the first version of nn_ops.cpp), at 1, 2 and 3 threads;
// (2) a whole training run gives the same bits at 1 and 2 threads;
// (3) the pool: every index once, exceptions carried back, nested calls serial.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <vector>

#include "dgcs/cpu/nn_backend.h"
#include "dgcs/cpu/nn_ops.h"
#include "dgcs/cpu/nn_parallel.h"
#include "dgcs/math/philox.h"
#include "dgcs/nn/gan_trainer.h"

namespace {

using dgcs::cpu::nn::Conv2dGeom;
namespace ops = dgcs::cpu::nn;

// ---- the serial reference (the loops before threading and blocking) ----
namespace serial {

void linear_forward(const float* x, int batch, int in, int out, const float* w, const float* b, float* y) {
  for (int n = 0; n < batch; ++n) {
    const float* xn = x + std::size_t(n) * in;
    float* yn = y + std::size_t(n) * out;
    for (int o = 0; o < out; ++o) {
      const float* wo = w + std::size_t(o) * in;
      float s0 = 0, s1 = 0, s2 = 0, s3 = 0;
      int i = 0;
      for (; i + 4 <= in; i += 4) {
        s0 += wo[i] * xn[i];
        s1 += wo[i + 1] * xn[i + 1];
        s2 += wo[i + 2] * xn[i + 2];
        s3 += wo[i + 3] * xn[i + 3];
      }
      for (; i < in; ++i) s0 += wo[i] * xn[i];
      yn[o] = (b ? b[o] : 0.f) + ((s0 + s1) + (s2 + s3));
    }
  }
}

void linear_backward(const float* x, int batch, int in, int out, const float* w, const float* dy, float* dx, float* dw, float* db) {
  for (int n = 0; n < batch; ++n) {
    const float* xn = x + std::size_t(n) * in;
    const float* dyn = dy + std::size_t(n) * out;
    float* dxn = dx ? dx + std::size_t(n) * in : nullptr;
    if (dxn) std::fill(dxn, dxn + in, 0.f);
    for (int o = 0; o < out; ++o) {
      const float g = dyn[o];
      if (db) db[o] += g;
      if (g == 0.f) continue;
      const float* wo = w + std::size_t(o) * in;
      if (dxn)
        for (int i = 0; i < in; ++i) dxn[i] += g * wo[i];
      if (dw) {
        float* dwo = dw + std::size_t(o) * in;
        for (int i = 0; i < in; ++i) dwo[i] += g * xn[i];
      }
    }
  }
}

void im2col(const Conv2dGeom& g, const float* x, float* cols) {
  const int ho = g.ho(), wo = g.wo();
  for (int c = 0; c < g.c; ++c)
    for (int p = 0; p < g.k; ++p)
      for (int q = 0; q < g.k; ++q) {
        float* col = cols + std::size_t((c * g.k + p) * g.k + q) * ho * wo;
        for (int i = 0; i < ho; ++i)
          for (int j = 0; j < wo; ++j) {
            const int ih = i * g.stride - g.pad + p, iw = j * g.stride - g.pad + q;
            col[i * wo + j] = ih < 0 || ih >= g.h || iw < 0 || iw >= g.w ? 0.f : x[(c * g.h + ih) * g.w + iw];
          }
      }
}

void col2im_add(const Conv2dGeom& g, const float* dcols, float* dx) {
  const int ho = g.ho(), wo = g.wo();
  for (int c = 0; c < g.c; ++c)
    for (int p = 0; p < g.k; ++p)
      for (int q = 0; q < g.k; ++q) {
        const float* col = dcols + std::size_t((c * g.k + p) * g.k + q) * ho * wo;
        for (int i = 0; i < ho; ++i)
          for (int j = 0; j < wo; ++j) {
            const int ih = i * g.stride - g.pad + p, iw = j * g.stride - g.pad + q;
            if (ih >= 0 && ih < g.h && iw >= 0 && iw < g.w) dx[(c * g.h + ih) * g.w + iw] += col[i * wo + j];
          }
      }
}

void conv2d_forward(const Conv2dGeom& g, const float* x, int batch, const float* w, const float* b, float* y) {
  const std::size_t npos = std::size_t(g.ho()) * g.wo(), nr = std::size_t(g.c) * g.k * g.k;
  std::vector<float> cols(nr * npos);
  for (int n = 0; n < batch; ++n) {
    im2col(g, x + std::size_t(n) * g.c * g.h * g.w, cols.data());
    for (int o = 0; o < g.o; ++o) {
      float* yo = y + (std::size_t(n) * g.o + o) * npos;
      std::fill(yo, yo + npos, b ? b[o] : 0.f);
      const float* wo = w + std::size_t(o) * nr;
      for (std::size_t r = 0; r < nr; ++r) {
        const float wv = wo[r];
        const float* col = cols.data() + r * npos;
        for (std::size_t k = 0; k < npos; ++k) yo[k] += wv * col[k];
      }
    }
  }
}

void conv2d_backward(const Conv2dGeom& g, const float* x, int batch, const float* w, const float* dy, float* dx, float* dw, float* db) {
  const std::size_t npos = std::size_t(g.ho()) * g.wo(), nr = std::size_t(g.c) * g.k * g.k;
  std::vector<float> cols(dw ? nr * npos : 0), dcols(dx ? nr * npos : 0);
  if (dx) std::fill(dx, dx + std::size_t(batch) * g.c * g.h * g.w, 0.f);
  for (int n = 0; n < batch; ++n) {
    if (dw) im2col(g, x + std::size_t(n) * g.c * g.h * g.w, cols.data());
    if (dx) std::fill(dcols.begin(), dcols.end(), 0.f);
    for (int o = 0; o < g.o; ++o) {
      const float* dyo = dy + (std::size_t(n) * g.o + o) * npos;
      if (db) {
        float s = 0;
        for (std::size_t k = 0; k < npos; ++k) s += dyo[k];
        db[o] += s;
      }
      const float* wo = w + std::size_t(o) * nr;
      for (std::size_t r = 0; r < nr; ++r) {
        if (dw) {
          const float* col = cols.data() + r * npos;
          float s0 = 0, s1 = 0, s2 = 0, s3 = 0;
          std::size_t k = 0;
          for (; k + 4 <= npos; k += 4) {
            s0 += dyo[k] * col[k];
            s1 += dyo[k + 1] * col[k + 1];
            s2 += dyo[k + 2] * col[k + 2];
            s3 += dyo[k + 3] * col[k + 3];
          }
          for (; k < npos; ++k) s0 += dyo[k] * col[k];
          dw[std::size_t(o) * nr + r] += (s0 + s1) + (s2 + s3);
        }
        if (dx) {
          const float wv = wo[r];
          float* dcol = dcols.data() + r * npos;
          for (std::size_t k = 0; k < npos; ++k) dcol[k] += wv * dyo[k];
        }
      }
    }
    if (dx) col2im_add(g, dcols.data(), dx + std::size_t(n) * g.c * g.h * g.w);
  }
}

}  // namespace serial

std::vector<float> randoms(std::size_t n, std::uint64_t stream, double zero_share = 0) {
  dgcs::PhiloxStream rng(42, stream);
  std::vector<float> v(n);
  for (float& x : v) x = rng.uniform() < zero_share ? 0.f : float(rng.normal());
  return v;
}

struct ThreadsGuard {
  ~ThreadsGuard() { ops::set_num_threads(1); }
};

TEST(NnThreads, ConvolutionsAreBitIdenticalToTheSerialLoops) {
  ThreadsGuard guard;
  // (c, h, w, o, k, stride, pad, batch): odd sizes and channel counts (the kernels' tails), the
  // model's first layer, a batch larger than the backward's sample group (16), the model's last
  // two layers (long sums: 512 and 1024 terms) and a stride-1 layer of 13 x 21 positions (the tiled
  // kernels' column tails).
  const int cases[][8] = {{3, 7, 9, 5, 3, 1, 1, 3},     {2, 8, 8, 4, 4, 2, 1, 2},     {1, 5, 6, 3, 2, 3, 2, 4},
                          {4, 16, 32, 16, 4, 2, 1, 18}, {5, 9, 11, 7, 5, 2, 0, 1},    {6, 4, 8, 9, 4, 2, 1, 5},
                          {32, 16, 32, 64, 4, 2, 1, 3}, {64, 8, 16, 64, 4, 2, 1, 2},  {7, 13, 21, 6, 3, 1, 1, 2}};
  for (const auto& c : cases) {
    Conv2dGeom g;
    g.c = c[0], g.h = c[1], g.w = c[2], g.o = c[3], g.k = c[4], g.stride = c[5], g.pad = c[6];
    const int batch = c[7];
    const std::size_t nx = std::size_t(batch) * g.c * g.h * g.w, nw = std::size_t(g.o) * g.c * g.k * g.k,
                      ny = std::size_t(batch) * g.o * g.ho() * g.wo();
    const auto x = randoms(nx, 1), w = randoms(nw, 2), b = randoms(std::size_t(g.o), 3), dy = randoms(ny, 4);
    std::vector<float> y0(ny), dx0(nx), dw0(nw, 0.5f), db0(std::size_t(g.o), 0.25f);
    serial::conv2d_forward(g, x.data(), batch, w.data(), b.data(), y0.data());
    serial::conv2d_backward(g, x.data(), batch, w.data(), dy.data(), dx0.data(), dw0.data(), db0.data());
    for (int t : {1, 2, 3}) {
      ops::set_num_threads(t);
      std::vector<float> y(ny), dx(nx), dw(nw, 0.5f), db(std::size_t(g.o), 0.25f);
      ops::conv2d_forward(g, x.data(), batch, w.data(), b.data(), y.data());
      ops::conv2d_backward(g, x.data(), batch, w.data(), dy.data(), dx.data(), dw.data(), db.data());
      EXPECT_EQ(y, y0) << "forward, case c=" << g.c << " o=" << g.o << ", threads " << t;
      EXPECT_EQ(dx, dx0) << "dx, case c=" << g.c << " o=" << g.o << ", threads " << t;
      EXPECT_EQ(dw, dw0) << "dw, case c=" << g.c << " o=" << g.o << ", threads " << t;
      EXPECT_EQ(db, db0) << "db, case c=" << g.c << " o=" << g.o << ", threads " << t;
      // without a bias / with only some gradients
      std::vector<float> y1(ny), y2(ny), dwa(nw, 0.f), dwb(nw, 0.f);
      serial::conv2d_forward(g, x.data(), batch, w.data(), nullptr, y1.data());
      ops::conv2d_forward(g, x.data(), batch, w.data(), static_cast<const float*>(nullptr), y2.data());
      EXPECT_EQ(y1, y2);
      serial::conv2d_backward(g, x.data(), batch, w.data(), dy.data(), nullptr, dwa.data(), nullptr);
      ops::conv2d_backward(g, x.data(), batch, w.data(), dy.data(), static_cast<float*>(nullptr), dwb.data(), static_cast<float*>(nullptr));
      EXPECT_EQ(dwa, dwb);
    }
  }
}

TEST(NnThreads, LinearIsBitIdenticalToTheSerialLoops) {
  ThreadsGuard guard;
  const int cases[][3] = {{1, 3, 2}, {5, 7, 3}, {64, 80, 256}, {128, 256, 256}, {33, 2048, 64}};
  for (const auto& c : cases) {
    const int batch = c[0], in = c[1], out = c[2];
    const auto x = randoms(std::size_t(batch) * in, 5), w = randoms(std::size_t(out) * in, 6), b = randoms(std::size_t(out), 7);
    const auto dy = randoms(std::size_t(batch) * out, 8, 0.3);  // zeros: the skipped rows
    std::vector<float> y0(std::size_t(batch) * out), dx0(std::size_t(batch) * in), dw0(std::size_t(out) * in, 1.f), db0(std::size_t(out), 2.f);
    serial::linear_forward(x.data(), batch, in, out, w.data(), b.data(), y0.data());
    serial::linear_backward(x.data(), batch, in, out, w.data(), dy.data(), dx0.data(), dw0.data(), db0.data());
    for (int t : {1, 2, 3}) {
      ops::set_num_threads(t);
      std::vector<float> y(y0.size()), dx(dx0.size()), dw(dw0.size(), 1.f), db(db0.size(), 2.f);
      ops::linear_forward(x.data(), batch, in, out, w.data(), b.data(), y.data());
      ops::linear_backward(x.data(), batch, in, out, w.data(), dy.data(), dx.data(), dw.data(), db.data());
      EXPECT_EQ(y, y0) << batch << "x" << in << "->" << out << ", threads " << t;
      EXPECT_EQ(dx, dx0) << batch << "x" << in << "->" << out << ", threads " << t;
      EXPECT_EQ(dw, dw0) << batch << "x" << in << "->" << out << ", threads " << t;
      EXPECT_EQ(db, db0) << batch << "x" << in << "->" << out << ", threads " << t;
    }
  }
}

TEST(NnThreads, ATrainingRunIsTheSameAtOneAndTwoThreads) {
  ThreadsGuard guard;
  using namespace dgcs::nn;
  GanModelConfig mc;
  mc.x_dim = 6;
  mc.z_dim = 3;
  mc.tau_shape = {2, 16, 32};
  mc.encoder_channels = {4, 8};
  mc.feature_dim = 8;
  mc.generator_hidden = {24, 24};
  mc.critic_hidden = {24, 24};
  const GanModel model = make_gan_model(mc);
  GanDataset data;
  data.tau = Tensor({5, 2, 16, 32});
  data.tau.values() = randoms(std::size_t(data.tau.size()), 9);
  data.x = Tensor({10, 6});
  data.x.values() = randoms(60, 10);
  for (int i = 0; i < 10; ++i) data.instance.push_back(i / 2);
  GanTrainConfig cfg;
  cfg.batch = 20;  // > the conv backward's group of 16 samples
  cfg.critic_steps = 2;
  cfg.seed = 5;
  std::vector<float> g[2], d[2];
  for (int t : {1, 2}) {
    ops::set_num_threads(t);
    dgcs::cpu::CpuNnBackend be;
    GanTrainer tr(model, cfg, be, data, nullptr);
    for (int i = 0; i < 3; ++i) tr.step();
    g[t - 1] = tr.generator_params();
    d[t - 1] = tr.critic_params();
  }
  EXPECT_EQ(g[0], g[1]);
  EXPECT_EQ(d[0], d[1]);
}

TEST(NnThreads, ThePoolCoversEveryIndexOnceAndCarriesExceptions) {
  ThreadsGuard guard;
  for (int t : {1, 2, 5}) {
    ops::set_num_threads(t);
    EXPECT_EQ(ops::num_threads(), t);
    for (std::int64_t n : {0, 1, 7, 1000}) {
      std::vector<std::atomic<int>> hits(static_cast<std::size_t>(n));
      ops::parallel_for(n, 3, [&](std::int64_t a, std::int64_t e) {
        // nested: runs serially inside the chunk
        ops::parallel_for(e - a, 1, [&](std::int64_t a2, std::int64_t e2) {
          for (std::int64_t i = a + a2; i < a + e2; ++i) ++hits[std::size_t(i)];
        });
      });
      for (std::int64_t i = 0; i < n; ++i) ASSERT_EQ(hits[std::size_t(i)].load(), 1) << "n " << n << ", index " << i << ", threads " << t;
    }
    EXPECT_THROW(ops::parallel_for(100, 1,
                                   [](std::int64_t a, std::int64_t) {
                                     if (a > 0 || true) throw std::runtime_error("boom");
                                   }),
                 std::runtime_error);
    // the pool still works afterwards
    std::atomic<int> sum{0};
    ops::parallel_for(10, 1, [&](std::int64_t a, std::int64_t e) { sum += int(e - a); });
    EXPECT_EQ(sum.load(), 10);
  }
}

}  // namespace
