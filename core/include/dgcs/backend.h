// One interface, several backends (cpu/ the reference, kernels/ CUDA): batched evaluation of a
// problem's constraints phi(x) and Jacobian in float32, the networks' precision. Batches are
// row-major: X [batch][n], F [batch][m], J [batch][nnz] (values in jacobian_structure order).
// A backend says which problems it supports; asking it for another throws (never a silent
// fallback).
#pragma once

#include <memory>
#include <string>

#include "dgcs/problem/problem.h"

namespace dgcs {

// A set of problem instances (one task, one layout) prepared on a backend for the analytic term of
// eq. (6): the generator's loss adds beta E ||phi(x~)||^2 and needs its gradient 2 J^T phi.
class ProblemBatch {
 public:
  virtual ~ProblemBatch() = default;
  virtual int num_variables() const = 0;
  virtual int instances() const = 0;
  // For rows x (batch x n, backend memory: host pointers on the CPU) of instances instance[b]:
  //   sq[b]   = sum_r (s_r phi_r(x_b))^2, phi the paper's (inequality rows max(0, phi)), s_r the row's scale;
  //   grad[b] = d sq[b] / d x_b = 2 J^T S^2 phi (grad may be nullptr: values only).
  // stream: the backend's stream (cudaStream_t on CUDA), nullptr on the CPU.
  virtual void violation_sq(const float* x, const int* instance, int batch, float* sq, float* grad, void* stream) const = 0;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;
  virtual bool supports(const Problem& problem) const = 0;
  // Host pointers. J may be nullptr (values only).
  virtual void evaluate_batch(const Problem& problem, const float* X, int batch, float* F, float* J) const = 0;
};

}  // namespace dgcs
