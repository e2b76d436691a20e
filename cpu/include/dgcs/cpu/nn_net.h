// Running a layer list (dgcs/nn/model.h) on the CPU: forward keeps every layer's input, backward
// goes back through them. Pinocchio's split: the description (Net) is immutable, the workspace
// (NetData) is per caller and reused between calls of the same batch size.
// Templated on the scalar (float for training, double for the gradient checks); the parameters
// are the net's flat buffer, in model.h's layout.
#pragma once

#include <cstdint>
#include <vector>

#include "dgcs/nn/model.h"

namespace dgcs::cpu::nn {

using dgcs::nn::ConditionalNet;
using dgcs::nn::Net;

template <class T>
struct NetData {
  int batch = 0;
  std::vector<dgcs::nn::Shape> shapes;      // per sample: shapes[i] is layer i's input
  std::vector<std::int64_t> param_offsets;  // per layer
  std::vector<std::vector<T>> act;          // act[i]: batch x shapes[i]; act.back(): the output
  std::vector<std::vector<T>> grad;         // grad[i]: d loss / d act[i] (after net_backward)
  const T* output() const { return act.back().data(); }
};

// Runs the net on `batch` samples of input (batch x net.input, copied into data.act[0]).
template <class T> void net_forward(const Net& net, const T* params, const T* input, int batch, NetData<T>& data);
// Back from dout (batch x output) through the activations of the last net_forward: accumulates the
// parameter gradient into dparams (nullable) and writes the input gradient into dinput (nullable:
// then the first layer's input gradient is not computed at all). data.grad[i] holds d/d act[i]
// for every i >= 1 (and i = 0 when dinput is set).
template <class T>
void net_backward(const Net& net, const T* params, const T* dout, NetData<T>& data, T* dparams, T* dinput);

// A conditional net: encoder on tau, then the MLP on [side, features] (model.h).
template <class T>
struct CondData {
  int batch = 0;
  NetData<T> enc, mlp;
  std::vector<T> din;  // d / d [side, features], batch x (side + features)
  std::vector<T> dfeat;
  const T* output() const { return mlp.output(); }
  const T* features() const;  // batch x feature_dim: the encoder's output (or tau with no encoder)
  const T* tau = nullptr;     // the last tau (with no encoder layers the features are tau itself)
  int tau_rows = 0;           // the last forward's: batch, or 1 (one tau for every row)
  std::vector<T> shared_feat; // with tau_rows 1: the features repeated for every row
};
// side: batch x side_dim; tau: tau_rows x tau_shape, tau_rows = batch (the default, <= 0) or 1 (one
// tau for every row: the encoder runs once, and its backward takes the sum over the rows).
template <class T>
void cond_forward(const ConditionalNet& net, const T* params, const T* side, const T* tau, int batch, CondData<T>& data,
                  int tau_rows = 0);
// Accumulates the parameter gradient into dparams (nullable: the encoder is then skipped) and
// writes d / d side into dside (nullable).
template <class T>
void cond_backward(const ConditionalNet& net, const T* params, const T* dout, CondData<T>& data, T* dparams, T* dside);

}  // namespace dgcs::cpu::nn
