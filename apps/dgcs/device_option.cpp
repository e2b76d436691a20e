#include "device_option.h"

#include "cli.h"
#include "dgcs/cpu/cpu_backend.h"
#include "dgcs/cpu/nn_backend.h"
#include "dgcs/error.h"

#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/cuda_backend.h"
#include "dgcs/cuda/device.h"
#include "dgcs/kernels/nn_backend.h"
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

}  // namespace dgcs::cli
