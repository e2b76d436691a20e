#include "dgcs/cuda/device.h"

#include <cuda_runtime.h>

#include <cstdio>
#include <exception>
#include <string>
#include <thread>
#include <vector>

namespace dgcs::cuda {

void throw_cuda_error(int error, const char* expr, const char* file, int line) {
  const auto e = static_cast<cudaError_t>(error);
  throw Error(std::string("CUDA error ") + cudaGetErrorName(e) + " (" + cudaGetErrorString(e) + ") in `" + expr +
              "` (" + file + ":" + std::to_string(line) + ")");
}

int cuda_device_count() {
  int n = 0;
  if (cudaGetDeviceCount(&n) != cudaSuccess) {
    (void)cudaGetLastError();  // no driver or no GPU: reset the last-error state, report none
    return 0;
  }
  return n;
}

std::string cuda_device_name() {
  if (cuda_device_count() == 0) return "";
  int dev = 0;
  cudaDeviceProp prop{};
  if (cudaGetDevice(&dev) != cudaSuccess || cudaGetDeviceProperties(&prop, dev) != cudaSuccess) {
    (void)cudaGetLastError();
    return "";
  }
  return prop.name;
}

void set_cuda_device(int device) {
  const int n = cuda_device_count();
  DGCS_CHECK(device >= 0 && device < n, "CUDA device " + std::to_string(device) + " does not exist (" + std::to_string(n) + " present)");
  DGCS_CUDA_CHECK(cudaSetDevice(device));
}

void on_devices(int n, const std::function<void(int device)>& fn) {
  DGCS_CHECK(n >= 1, "on_devices: n must be >= 1");
  if (n == 1) {
    fn(0);
    return;
  }
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(n));
  std::vector<std::thread> threads;
  for (int d = 0; d < n; ++d)
    threads.emplace_back([&, d] {
      try {
        set_cuda_device(d);
        fn(d);
      } catch (...) {
        errors[std::size_t(d)] = std::current_exception();
      }
    });
  for (std::thread& t : threads) t.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

void* device_malloc(std::size_t bytes) {
  void* p = nullptr;
  DGCS_CUDA_CHECK(cudaMalloc(&p, bytes));
  return p;
}

void device_free(void* ptr) noexcept {
  if (!ptr) return;
  const cudaError_t e = cudaFree(ptr);
  if (e != cudaSuccess) std::fprintf(stderr, "dgcs: warning: cudaFree failed: %s\n", cudaGetErrorString(e));
}

void copy_to_host(void* dst_host, const void* src_device, std::size_t bytes) {
  if (bytes == 0) return;
  DGCS_CUDA_CHECK(cudaMemcpy(dst_host, src_device, bytes, cudaMemcpyDeviceToHost));
}

void copy_to_device(void* dst_device, const void* src_host, std::size_t bytes) {
  if (bytes == 0) return;
  DGCS_CUDA_CHECK(cudaMemcpy(dst_device, src_host, bytes, cudaMemcpyHostToDevice));
}

}  // namespace dgcs::cuda
