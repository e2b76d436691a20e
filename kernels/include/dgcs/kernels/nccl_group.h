// Data-parallel training over the GPUs of this process through NCCL (docs/multi-gpu.md): one
// communicator per GPU (ncclCommInitAll), each replica's gradients averaged by an all-reduce on
// its backend's stream (capturable: the step graph holds it). libnccl is loaded at run time
// (dlopen), so dgcs builds and runs without NCCL; only a run with several replicas on GPUs needs
// it. Where: $DGCS_NCCL_LIBRARY (a path to libnccl.so.2) if set, else libnccl.so.2 on the
// library path. No CUDA headers here.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dgcs/nn/data_parallel.h"

namespace dgcs::cuda {

class NcclGroup final : public dgcs::nn::ReducerGroup {
 public:
  // One communicator per entry of `devices` (distinct CUDA device indices); rank r is devices[r].
  // Throws dgcs::Error naming the library and what failed (not loadable, a device missing, NCCL's
  // own error string).
  explicit NcclGroup(const std::vector<int>& devices);
  ~NcclGroup() override;
  NcclGroup(const NcclGroup&) = delete;
  NcclGroup& operator=(const NcclGroup&) = delete;
  int world() const override;
  // Rank r's reducer; stream: the cudaStream_t its ops go to when the trainer passes the null
  // Stream (the rank's CudaNnBackend::stream_handle()). Call from a thread whose current device
  // is devices[r]; mean() checks it.
  dgcs::nn::GradientReducer& reducer(int rank, void* stream);
  // ncclCommAbort on every communicator: a replica waiting in an all-reduce whose peer failed gets
  // an error instead of waiting forever. The group is unusable afterwards.
  void abort() noexcept override;
  // What was loaded: "<path> (NCCL 2.28.9)".
  std::string library() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dgcs::cuda
