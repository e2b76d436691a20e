// NcclGroup (dgcs/kernels/nccl_group.h): NCCL loaded at run time, one communicator per GPU, the
// replicas' mean as an in-place all-reduce (sum) and a division by the replica count.
#include "dgcs/kernels/nccl_group.h"

#include <cuda_runtime.h>
#include <dlfcn.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <mutex>
#include <string>

#include "dgcs/cuda/device.h"
#include "nn_internal.cuh"

#if __has_include(<nccl.h>)
#include <nccl.h>
static_assert(ncclFloat32 == 7 && ncclSum == 0 && ncclSuccess == 0, "NCCL's ABI values differ from the ones dgcs loads by");
#endif

namespace dgcs::cuda {
namespace {

// The few NCCL entry points dgcs calls, with NCCL's C ABI (enums passed as int; stable since 2.0).
using Comm = struct ncclComm*;
constexpr int kFloat32 = 7, kSum = 0;
struct Nccl {
  std::string path, error;
  int version = 0;
  int (*get_version)(int*) = nullptr;
  int (*comm_init_all)(Comm*, int, const int*) = nullptr;
  int (*comm_destroy)(Comm) = nullptr;
  int (*comm_abort)(Comm) = nullptr;
  int (*all_reduce)(const void*, void*, std::size_t, int, int, Comm, cudaStream_t) = nullptr;
  const char* (*error_string)(int) = nullptr;
};

template <class F>
bool bind(void* lib, const char* name, F& f, std::string& error) {
  f = reinterpret_cast<F>(dlsym(lib, name));
  if (!f) error = std::string("no symbol ") + name;
  return f != nullptr;
}

// Loaded once, never unloaded (NCCL keeps threads and state for the process's life).
const Nccl& nccl() {
  static Nccl n;
  static std::once_flag once;
  std::call_once(once, [] {
    const char* env = std::getenv("DGCS_NCCL_LIBRARY");
    n.path = env && *env ? env : "libnccl.so.2";
    void* lib = dlopen(n.path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
      const char* e = dlerror();
      n.error = "cannot load " + n.path + " (" + (e ? e : "?") + ")";
      return;
    }
    std::string e;
    if (!bind(lib, "ncclGetVersion", n.get_version, e) || !bind(lib, "ncclCommInitAll", n.comm_init_all, e) ||
        !bind(lib, "ncclCommDestroy", n.comm_destroy, e) || !bind(lib, "ncclCommAbort", n.comm_abort, e) ||
        !bind(lib, "ncclAllReduce", n.all_reduce, e) || !bind(lib, "ncclGetErrorString", n.error_string, e)) {
      n.error = n.path + ": " + e;
      return;
    }
    if (n.get_version(&n.version) != 0) n.version = 0;
    // 2.9: CUDA graph capture of collectives, and the version code major * 10000 + minor * 100 + patch
    if (n.version < 20900) n.error = n.path + " is NCCL " + std::to_string(n.version) + " (code); dgcs needs NCCL 2.9 or later";
  });
  DGCS_CHECK(n.error.empty(), "NCCL: " + n.error + "; several GPUs need NCCL: install it, or set DGCS_NCCL_LIBRARY to its libnccl.so.2");
  return n;
}

std::string version_text(int v) {
  // 2.9 and later: major * 10000 + minor * 100 + patch
  return std::to_string(v / 10000) + "." + std::to_string(v / 100 % 100) + "." + std::to_string(v % 100);
}

void check(int result, const char* what) {
  if (result == 0) return;
  throw Error(std::string("NCCL: ") + what + " failed: " + nccl().error_string(result) + " (error " + std::to_string(result) + ")");
}

__global__ void divide_kernel(float* buf, std::int64_t n, float d) {
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < n; i += std::int64_t(gridDim.x) * blockDim.x)
    buf[i] /= d;
}

}  // namespace

struct NcclGroup::Impl {
  std::vector<int> devices;
  std::vector<Comm> comms;
  std::atomic<bool> aborted{false};
  class Member;
  std::vector<std::unique_ptr<Member>> members;
};

class NcclGroup::Impl::Member final : public dgcs::nn::GradientReducer {
 public:
  Member(Impl& g, int rank, void* stream) : g_(g), rank_(rank), stream_(static_cast<cudaStream_t>(stream)) {}
  int world() const override { return int(g_.devices.size()); }
  int rank() const override { return rank_; }
  void bind(void* stream) { stream_ = static_cast<cudaStream_t>(stream); }
  void mean(float* buf, std::int64_t n, dgcs::nn::Stream st) override {
    DGCS_CHECK(!g_.aborted, "NCCL: another replica failed (the group was aborted)");
    if (n <= 0) return;
    int dev = -1;
    DGCS_CUDA_CHECK(cudaGetDevice(&dev));
    DGCS_CHECK(dev == g_.devices[std::size_t(rank_)], "NCCL: replica " + std::to_string(rank_) + " runs on device " +
                                                           std::to_string(dev) + ", its communicator on device " +
                                                           std::to_string(g_.devices[std::size_t(rank_)]));
    const cudaStream_t s = st.handle ? static_cast<cudaStream_t>(st.handle) : stream_;
    check(nccl().all_reduce(buf, buf, std::size_t(n), kFloat32, kSum, g_.comms[std::size_t(rank_)], s), "ncclAllReduce");
    if (world() > 1) {
      const unsigned grid = unsigned(std::min<std::int64_t>((n + 255) / 256, 65535 * 8));
      divide_kernel<<<grid, 256, 0, s>>>(buf, n, float(world()));
      DGCS_CUDA_LAUNCH_CHECK("divide_kernel");
    }
  }

 private:
  Impl& g_;
  int rank_;
  cudaStream_t stream_;
};

NcclGroup::NcclGroup(const std::vector<int>& devices) : impl_(std::make_unique<Impl>()) {
  DGCS_CHECK(!devices.empty(), "NcclGroup: no devices");
  const int count = cuda_device_count();
  for (std::size_t i = 0; i < devices.size(); ++i) {
    DGCS_CHECK(devices[i] >= 0 && devices[i] < count,
               "NcclGroup: device " + std::to_string(devices[i]) + " does not exist (" + std::to_string(count) + " present)");
    for (std::size_t j = 0; j < i; ++j) DGCS_CHECK(devices[j] != devices[i], "NcclGroup: device " + std::to_string(devices[i]) + " twice");
  }
  // NVLink multicast stays off (the GPU machines' rule; a user's explicit setting wins)
  setenv("NCCL_NVLS_ENABLE", "0", 0);
  const Nccl& n = nccl();
  int current = 0;
  DGCS_CUDA_CHECK(cudaGetDevice(&current));
  impl_->devices = devices;
  impl_->comms.assign(devices.size(), nullptr);
  const int r = n.comm_init_all(impl_->comms.data(), int(devices.size()), devices.data());
  (void)cudaSetDevice(current);
  if (r != 0) impl_->comms.clear();
  check(r, "ncclCommInitAll");
  impl_->members.resize(devices.size());
}

NcclGroup::~NcclGroup() {
  if (!impl_ || impl_->aborted) return;
  for (Comm c : impl_->comms)
    if (c) (void)nccl().comm_destroy(c);
}

int NcclGroup::world() const { return int(impl_->devices.size()); }

dgcs::nn::GradientReducer& NcclGroup::reducer(int rank, void* stream) {
  DGCS_CHECK(rank >= 0 && rank < world(), "NcclGroup: rank " + std::to_string(rank) + " out of 0 .. " + std::to_string(world() - 1));
  auto& m = impl_->members[std::size_t(rank)];  // made once: a trainer keeps its pointer
  if (!m)
    m = std::make_unique<Impl::Member>(*impl_, rank, stream);
  else
    m->bind(stream);
  return *m;
}

void NcclGroup::abort() noexcept {
  if (impl_->aborted.exchange(true)) return;
  for (Comm c : impl_->comms)
    if (c) (void)nccl().comm_abort(c);
}

std::string NcclGroup::library() const { return nccl().path + " (NCCL " + version_text(nccl().version) + ")"; }

}  // namespace dgcs::cuda
