// The replicas of a data-parallel `dgcs train` (`--gpus N|all`, or `--replicas N` on either device;
// docs/multi-gpu.md). Rank 0 is the command's own loop on the calling thread (it logs, evaluates
// and saves); ranks 1 .. N-1 run the same steps on threads of their own, rank r on CUDA device r
// (on the CPU: threads sharing the cores, a check of the data-parallel path, no faster). The
// replicas average their gradients through NCCL on GPUs, through ThreadReducerGroup on the CPU.
#pragma once

#include <atomic>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <thread>
#include <string>
#include <vector>

#include "device_option.h"
#include "dgcs/nn/data_parallel.h"
#include "dgcs/nn/nn_backend.h"

namespace dgcs::cli {

class TrainReplicas {
 public:
  // world >= 1; on CUDA, world <= the device count (dgcs::Error naming both otherwise).
  TrainReplicas(Device device, int world);
  ~TrainReplicas();  // aborts and joins replicas still running
  TrainReplicas(const TrainReplicas&) = delete;
  TrainReplicas& operator=(const TrainReplicas&) = delete;

  int world() const { return world_; }
  // A line for the log: "2 replicas on CUDA devices 0-1 through NCCL (<library>)".
  std::string describe() const;
  // Rank r's place in the run, its reducer bound to `backend` (rank r's own, made on its thread).
  // world 1: no reducer (the plain run).
  nn::Replica replica(int rank, nn::NnBackend& backend);
  // Starts ranks 1 .. world - 1: body(rank) on a thread of its own whose current device is rank's.
  // A body that throws records its error (fail) and aborts the group (the others' collectives
  // fail instead of waiting).
  void start(const std::function<void(int rank)>& body);
  // Every rank calls it before each step: throws once the group is aborted.
  void check() const;
  // launch() (a replay of a captured step: it must not block) under the shared side of the abort
  // lock on GPUs, after check(): abort() waits for a launch in progress before it frees the
  // communicators, so no launch uses a freed one. On the CPU it is check() and launch().
  void guarded_launch(const std::function<void()>& launch);
  // Records a rank's failure; returns the first one recorded (in time), which is the one to report:
  // the others are usually the abort it caused.
  std::exception_ptr fail(std::exception_ptr e);
  // Releases every rank from its collectives (the failure of one); later check()s throw.
  void abort() noexcept;
  // Rank 0 failed with e: records it, releases the others, waits for them, and rethrows the first
  // failure recorded (a replica's, when e is the abort it caused).
  [[noreturn]] void fail_and_rethrow(std::exception_ptr e);
  // Waits for ranks 1 .. world - 1; rethrows the first failure recorded, if any.
  void join();

 private:
  Device device_;
  int world_;
  std::unique_ptr<nn::ReducerGroup> group_;
  std::vector<std::thread> threads_;
  mutable std::shared_mutex abort_mu_;  // shared: a launch in progress; exclusive: abort
  std::atomic<bool> aborted_{false};
  std::mutex fail_mu_;
  std::exception_ptr first_error_;
};

}  // namespace dgcs::cli
