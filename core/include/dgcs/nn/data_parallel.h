// Data-parallel training (docs/multi-gpu.md): N replicas of one run, each on its own backend (one
// GPU each), train the same networks on slices of one batch. Replica r of a run of batch B draws
// rows, z and eps numbers r B/N .. (r+1) B/N - 1 of the draws one run of batch B makes (the draws'
// `first`, nn_backend.h), computes its gradients as means over its B/N rows, and the replicas'
// gradients are averaged before each Adam step, so every replica holds the same parameters and the
// run equals one run of batch B up to the order of the batch's sums (tested on the CPU:
// tests/test_nn_data_parallel.cpp). The reducer is the only collective the trainers need.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "dgcs/nn/nn_backend.h"

namespace dgcs::nn {

// One replica's end of the collective. mean() is called by every replica with buffers of the same
// size in the same order; afterwards each replica's buf holds the same values (the same bits on
// every replica): sum over replicas, in rank order or the reducer's own, divided by world().
class GradientReducer {
 public:
  virtual ~GradientReducer() = default;
  virtual int world() const = 0;
  virtual int rank() const = 0;
  // Queued on st (a backend stream) where the reducer's backend is asynchronous.
  virtual void mean(float* buf, std::int64_t n, Stream st) = 0;
};

// The replica of a data-parallel run a trainer is (none: a plain run).
struct Replica {
  GradientReducer* reducer = nullptr;  // not owned; must outlive the trainer
  int world() const { return reducer ? reducer->world() : 1; }
  int rank() const { return reducer ? reducer->rank() : 0; }
};

// The replicas' collective as a whole: one reducer per rank, and abort() for a replica that
// failed, which releases the others from the collective they wait in (later calls throw).
class ReducerGroup {
 public:
  virtual ~ReducerGroup() = default;
  virtual int world() const = 0;
  virtual void abort() noexcept = 0;
};

// Checks that a batch splits over the replicas: throws dgcs::Error naming both otherwise.
int local_batch(int batch, const Replica& replica);

// Replicas on host memory in one process, one thread each (the CPU backend): a reusable barrier,
// sums in rank order (so the bits do not depend on thread timing). For tests and CPU runs; GPU
// replicas use NCCL (dgcs/kernels/nccl_group.h).
class ThreadReducerGroup final : public ReducerGroup {
 public:
  explicit ThreadReducerGroup(int world);
  ~ThreadReducerGroup() override;
  ThreadReducerGroup(const ThreadReducerGroup&) = delete;
  ThreadReducerGroup& operator=(const ThreadReducerGroup&) = delete;
  int world() const override { return world_; }
  GradientReducer& reducer(int rank);  // 0 <= rank < world
  // Releases every replica waiting in mean() with an error (a replica that failed calls it so
  // that the others do not wait for it forever); later mean() calls throw at once.
  void abort() noexcept override;

 private:
  class Member;
  friend class Member;
  void barrier();  // throws once aborted
  int world_;
  std::vector<std::unique_ptr<Member>> members_;
  std::vector<float*> bufs_;
  std::vector<std::int64_t> sizes_;
  std::mutex mu_;
  std::condition_variable cv_;
  int arrived_ = 0;
  std::uint64_t generation_ = 0;
  bool aborted_ = false;
};

}  // namespace dgcs::nn
