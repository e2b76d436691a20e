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

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;
  virtual bool supports(const Problem& problem) const = 0;
  // Host pointers. J may be nullptr (values only).
  virtual void evaluate_batch(const Problem& problem, const float* X, int batch, float* F, float* J) const = 0;
};

}  // namespace dgcs
