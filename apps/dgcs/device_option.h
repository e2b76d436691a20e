// `--device cpu|cuda|auto` of `dgcs train` and `dgcs sample`: which backend runs the networks and
// the analytic term. auto: the GPU when this build has CUDA and a CUDA device is present, else the
// CPU. The CPU reference and the CUDA backend give the same results within the tolerances of
// tests/gpu/test_gpu_nn_parity.cpp (not the same bits); the Ipopt projection always runs on the CPU.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dgcs/backend.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/nn/nn_backend.h"

namespace dgcs::cli {

enum class Device { cpu, cuda };

// Parses the option's text. UsageError for anything but cpu, cuda, auto; dgcs::Error for cuda
// where this build has no CUDA or no CUDA device is present (saying which).
Device resolve_device(const std::string& option);
const char* device_name(Device d);
// CUDA devices present (0 without CUDA or a GPU).
int gpu_count();
// `--gpus N|all` (absent: 1): UsageError for anything but a count >= 1 or "all"; dgcs::Error when
// more GPUs are asked for than are present (naming both; CUDA_VISIBLE_DEVICES decides which).
int parse_gpus(const std::optional<std::string>& value);
// fn(r) for r = 0 .. gpus - 1, each on a thread of its own whose current CUDA device is r (gpus 1:
// on this thread, its device as it is); waits for all, then rethrows the first error.
void on_gpus(int gpus, const std::function<void(int rank)>& fn);
// [0, n) in `parts` contiguous slices whose starts are multiples of `align` (the last slice takes
// the rest; slices may be empty): {begin, end} each.
std::vector<std::pair<std::int64_t, std::int64_t>> split_rows(std::int64_t n, int parts, int align);
// The GPU's name for the log line ("" on the CPU).
std::string device_description(Device d);

std::unique_ptr<nn::NnBackend> make_nn_backend(Device d);
// The backend that prepares the analytic term (Backend::prepare) in memory the network backend's
// ops read: host memory with `threads` threads on the CPU, device memory on CUDA.
std::unique_ptr<Backend> make_constraint_backend(Device d, int threads);

// Runs a trainer's steps. On CUDA the step is captured in a CUDA graph once a first step has
// run uncaptured (it sizes the buffers) and replayed from then on (the same bits:
// GpuNnParity.CapturedStepEqualsTheUncapturedStep); on the CPU each step is enqueued.
class StepRunner {
 public:
  // launch_guard (optional): runs each replay of the captured step (a data-parallel replica's
  // TrainReplicas::guarded_launch, which keeps an abort from freeing what the replay uses).
  using LaunchGuard = std::function<void(const std::function<void()>&)>;
  StepRunner(Device d, nn::GanTrainer& trainer, LaunchGuard launch_guard = {});
  ~StepRunner();
  StepRunner(const StepRunner&) = delete;
  StepRunner& operator=(const StepRunner&) = delete;
  nn::GanStepLog step();  // one step and its losses (synchronizes)

 private:
  struct Graph;
  Device device_;
  nn::GanTrainer& trainer_;
  LaunchGuard guard_;
  std::unique_ptr<Graph> graph_;
};

}  // namespace dgcs::cli
