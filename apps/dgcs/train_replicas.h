// The replicas of a data-parallel `dgcs train` (`--gpus N|all`, or `--replicas N` on either device;
// docs/multi-gpu.md). Rank 0 is the command's own loop on the calling thread (it logs, evaluates
// and saves); ranks 1 .. N-1 run the same steps on threads of their own, rank r on CUDA device r
// (on the CPU: threads sharing the cores, a check of the data-parallel path, no faster). The
// replicas average their gradients through NCCL on GPUs, through ThreadReducerGroup on the CPU.
#pragma once

#include <exception>
#include <functional>
#include <memory>
#include <thread>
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
  // A body that throws aborts the group (the others' collectives fail instead of waiting).
  void start(const std::function<void(int rank)>& body);
  // Rank 0 failed: the others are released from their collectives.
  void abort() noexcept;
  // Waits for ranks 1 .. world - 1; rethrows the first failure of one.
  void join();

 private:
  Device device_;
  int world_;
  std::unique_ptr<nn::ReducerGroup> group_;
  std::vector<std::thread> threads_;
  std::vector<std::exception_ptr> errors_;
};

}  // namespace dgcs::cli
