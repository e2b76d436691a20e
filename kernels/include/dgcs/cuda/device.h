// The CUDA backend's plumbing: error checks that throw, device counting that never throws,
// and a move-only RAII buffer of device memory. This header needs no CUDA headers, so code
// that only calls the backend (tests, the `dgcs` program, a user's project) builds without
// the CUDA toolkit; DGCS_CUDA_CHECK is for code that includes <cuda_runtime.h> itself.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <type_traits>
#include <utility>

#include "dgcs/error.h"

namespace dgcs::cuda {

// Throws dgcs::Error "CUDA error <name> (<message>) in `<expr>` (<file>:<line>)".
[[noreturn]] void throw_cuda_error(int error, const char* expr, const char* file, int line);

// The number of CUDA devices; 0 (never an exception) where there is no driver or no GPU.
int cuda_device_count();
// The current device's name ("NVIDIA H100 80GB HBM3"); "" where there is none.
std::string cuda_device_name();
// Makes `device` (0 .. cuda_device_count() - 1) the calling thread's current device; throws
// dgcs::Error naming it otherwise. The current device of a thread is where its backends live.
void set_cuda_device(int device);
// fn(d) for d = 0 .. n - 1, each on a host thread of its own whose current device is d (n 1: on
// the calling thread, its device as it is); waits for all, then rethrows the first error in device
// order. What several GPUs of one process share: sampling, projection (docs/multi-gpu.md).
void on_devices(int n, const std::function<void(int device)>& fn);

// Raw device memory and synchronous copies; throw dgcs::Error on failure. device_free never
// throws (it runs in destructors): a failure there is reported on stderr.
void* device_malloc(std::size_t bytes);
void device_free(void* ptr) noexcept;
void copy_to_host(void* dst_host, const void* src_device, std::size_t bytes);
void copy_to_device(void* dst_device, const void* src_host, std::size_t bytes);

// An array of `size()` elements of T in device memory, owned: freed when it goes out of scope.
// Move-only; the memory is uninitialized. T must be trivially copyable.
template <class T>
class DeviceBuffer {
  static_assert(std::is_trivially_copyable<T>::value, "DeviceBuffer<T>: T must be trivially copyable");

 public:
  DeviceBuffer() = default;
  explicit DeviceBuffer(std::size_t n) : ptr_(n ? static_cast<T*>(device_malloc(n * sizeof(T))) : nullptr), size_(n) {}
  ~DeviceBuffer() { device_free(ptr_); }
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  DeviceBuffer(DeviceBuffer&& o) noexcept : ptr_(std::exchange(o.ptr_, nullptr)), size_(std::exchange(o.size_, 0)) {}
  DeviceBuffer& operator=(DeviceBuffer&& o) noexcept {
    if (this != &o) {
      device_free(ptr_);
      ptr_ = std::exchange(o.ptr_, nullptr);
      size_ = std::exchange(o.size_, 0);
    }
    return *this;
  }

  T* data() { return ptr_; }
  const T* data() const { return ptr_; }
  std::size_t size() const { return size_; }
  std::size_t bytes() const { return size_ * sizeof(T); }

  void copy_to_host(T* dst, std::size_t n) const { ::dgcs::cuda::copy_to_host(dst, ptr_, checked(n)); }
  void copy_from_host(const T* src, std::size_t n) { ::dgcs::cuda::copy_to_device(ptr_, src, checked(n)); }

 private:
  std::size_t checked(std::size_t n) const {  // n * sizeof(T); throws when n > size()
    DGCS_CHECK(n <= size_, "DeviceBuffer: a copy of " + std::to_string(n) + " elements, the buffer holds " +
                               std::to_string(size_));
    return n * sizeof(T);
  }
  T* ptr_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace dgcs::cuda

// Checks the cudaError_t that `expr` returns; throws dgcs::Error with file:line and CUDA's
// message. Use where <cuda_runtime.h> is included.
#define DGCS_CUDA_CHECK(expr)                                                                   \
  do {                                                                                          \
    const cudaError_t dgcs_cuda_err_ = (expr);                                                  \
    if (dgcs_cuda_err_ != cudaSuccess)                                                          \
      ::dgcs::cuda::throw_cuda_error(static_cast<int>(dgcs_cuda_err_), #expr, __FILE__, __LINE__); \
  } while (0)
