#include "device_option.h"

#include <algorithm>

#include "cli.h"
#include "dgcs/cpu/cpu_backend.h"
#include "dgcs/cpu/nn_backend.h"
#include "dgcs/error.h"

#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/cuda_backend.h"
#include "dgcs/cuda/device.h"
#include "dgcs/kernels/nn_backend.h"
#include "dgcs/kernels/nn_graph.h"
#endif

namespace dgcs::cli {

Device resolve_device(const std::string& option) {
  if (option != "cpu" && option != "cuda" && option != "auto")
    throw UsageError{"--device must be cpu, cuda or auto, got '" + option + "'"};
  if (option == "cpu") return Device::cpu;
#if defined(DGCS_WITH_CUDA)
  const bool gpu = cuda::cuda_device_count() > 0;
  if (option == "auto") return gpu ? Device::cuda : Device::cpu;
  if (!gpu) throw Error("--device cuda: no CUDA device is present here (or no driver); use --device cpu or auto");
  return Device::cuda;
#else
  if (option == "auto") return Device::cpu;
  throw Error("--device cuda: this dgcs was built without CUDA (configure with nvcc present, DGCS_CUDA=ON); use --device cpu or auto");
#endif
}

const char* device_name(Device d) { return d == Device::cuda ? "cuda" : "cpu"; }

int gpu_count() {
#if defined(DGCS_WITH_CUDA)
  return cuda::cuda_device_count();
#else
  return 0;
#endif
}

int parse_gpus(const std::optional<std::string>& value) {
  if (!value) return 1;
  long long n = 0;
  if (*value == "all") {
    n = gpu_count();
    if (n == 0) throw Error("--gpus all: no CUDA device is present here (or this dgcs was built without CUDA)");
  } else {
    n = parse_int(*value, "--gpus");
    if (n < 1 || n > 64) throw UsageError{"--gpus must be in 1 .. 64 or all, got " + *value};
  }
  const int present = gpu_count();
  if (n > present)
    throw Error("--gpus " + std::to_string(n) + ": " + std::to_string(present) + " CUDA device(s) present (CUDA_VISIBLE_DEVICES decides which)");
  return int(n);
}

void on_gpus(int gpus, const std::function<void(int rank)>& fn) {
  DGCS_CHECK(gpus >= 1, "on_gpus: gpus must be >= 1");
#if defined(DGCS_WITH_CUDA)
  cuda::on_devices(gpus, fn);
#else
  DGCS_CHECK(gpus == 1, "several GPUs: this dgcs was built without CUDA");
  fn(0);
#endif
}

std::vector<std::pair<std::int64_t, std::int64_t>> split_rows(std::int64_t n, int parts, int align) {
  DGCS_CHECK(n >= 0 && parts >= 1 && align >= 1, "split_rows: n >= 0, parts >= 1, align >= 1 needed");
  const std::int64_t blocks = (n + align - 1) / align;
  std::vector<std::pair<std::int64_t, std::int64_t>> out;
  for (int r = 0; r < parts; ++r) {
    const std::int64_t a = std::min(n, blocks * r / parts * align), b = std::min(n, blocks * (r + 1) / parts * align);
    out.emplace_back(a, r + 1 == parts ? n : b);
  }
  return out;
}

std::string device_description(Device d) {
#if defined(DGCS_WITH_CUDA)
  if (d == Device::cuda) return cuda::cuda_device_name();
#else
  (void)d;
#endif
  return "";
}

std::unique_ptr<nn::NnBackend> make_nn_backend(Device d) {
#if defined(DGCS_WITH_CUDA)
  if (d == Device::cuda) return std::make_unique<cuda::CudaNnBackend>();
#endif
  if (d == Device::cuda) throw Error("--device cuda: this dgcs was built without CUDA");
  return std::make_unique<cpu::CpuNnBackend>();
}

std::unique_ptr<Backend> make_constraint_backend(Device d, int threads) {
#if defined(DGCS_WITH_CUDA)
  if (d == Device::cuda) return std::make_unique<cuda::CudaBackend>();
#endif
  if (d == Device::cuda) throw Error("--device cuda: this dgcs was built without CUDA");
  return std::make_unique<cpu::CpuBackend>(threads);
}

#if defined(DGCS_WITH_CUDA)
struct StepRunner::Graph {
  cuda::StepGraph graph;
  explicit Graph(nn::GanTrainer& t) : graph(t) {}
};
#else
struct StepRunner::Graph {};
#endif

StepRunner::StepRunner(Device d, nn::GanTrainer& trainer, LaunchGuard launch_guard)
    : device_(d), trainer_(trainer), guard_(std::move(launch_guard)) {}
StepRunner::~StepRunner() = default;

nn::GanStepLog StepRunner::step() {
#if defined(DGCS_WITH_CUDA)
  if (device_ == Device::cuda) {
    if (!graph_) {
      const nn::GanStepLog first = trainer_.step();  // uncaptured: sizes the contexts and the workspace
      graph_ = std::make_unique<Graph>(trainer_);
      return first;
    }
    if (guard_)
      guard_([this] { graph_->graph.replay(); });
    else
      graph_->graph.replay();
    return trainer_.last_log();
  }
#endif
  return trainer_.step();
}

}  // namespace dgcs::cli
