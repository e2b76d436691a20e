#include "train_replicas.h"

#include <string>

#include "dgcs/error.h"

#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/device.h"
#include "dgcs/kernels/nccl_group.h"
#include "dgcs/kernels/nn_backend.h"
#endif

namespace dgcs::cli {

TrainReplicas::TrainReplicas(Device device, int world) : device_(device), world_(world) {
  DGCS_CHECK(world >= 1, "the replica count must be >= 1, got " + std::to_string(world));
  if (world == 1) return;
  if (device == Device::cpu) {
    group_ = std::make_unique<nn::ThreadReducerGroup>(world);
    return;
  }
#if defined(DGCS_WITH_CUDA)
  std::vector<int> devices;  // NcclGroup refuses devices that are not present, naming the count
  for (int r = 0; r < world; ++r) devices.push_back(r);
  group_ = std::make_unique<cuda::NcclGroup>(devices);
#else
  throw Error("several GPUs: this dgcs was built without CUDA");
#endif
}

TrainReplicas::~TrainReplicas() {
  bool running = false;
  for (std::thread& t : threads_) running = running || t.joinable();
  if (running) {
    abort();
    for (std::thread& t : threads_)
      if (t.joinable()) t.join();
  }
}

std::string TrainReplicas::describe() const {
  if (world_ == 1) return "1 replica";
  if (device_ == Device::cpu) return std::to_string(world_) + " replicas on CPU threads (a check of the data-parallel path)";
#if defined(DGCS_WITH_CUDA)
  return std::to_string(world_) + " replicas on CUDA devices 0-" + std::to_string(world_ - 1) + " through " +
         static_cast<cuda::NcclGroup&>(*group_).library();
#else
  return "";
#endif
}

nn::Replica TrainReplicas::replica(int rank, nn::NnBackend& backend) {
  DGCS_CHECK(rank >= 0 && rank < world_, "TrainReplicas: rank out of range");
  if (world_ == 1) return {};
  if (device_ == Device::cpu) return nn::Replica{&static_cast<nn::ThreadReducerGroup&>(*group_).reducer(rank)};
#if defined(DGCS_WITH_CUDA)
  auto* be = dynamic_cast<cuda::CudaNnBackend*>(&backend);
  DGCS_CHECK(be != nullptr, "TrainReplicas: a GPU replica needs the CUDA backend");
  return nn::Replica{&static_cast<cuda::NcclGroup&>(*group_).reducer(rank, be->stream_handle())};
#else
  (void)backend;
  return {};
#endif
}

void TrainReplicas::start(const std::function<void(int rank)>& body) {
  DGCS_CHECK(threads_.empty(), "TrainReplicas: started twice");
  for (int r = 1; r < world_; ++r)
    threads_.emplace_back([this, body, r] {
      try {
#if defined(DGCS_WITH_CUDA)
        if (device_ == Device::cuda) cuda::set_cuda_device(r);
#endif
        body(r);
      } catch (...) {
        fail(std::current_exception());
        abort();
      }
    });
}

void TrainReplicas::check() const {
  if (aborted_.load()) throw Error("data parallel: another replica failed (the group was aborted)");
}

void TrainReplicas::guarded_launch(const std::function<void()>& launch) {
  if (device_ == Device::cpu || world_ == 1) {
    check();
    launch();
    return;
  }
  std::shared_lock<std::shared_mutex> lock(abort_mu_);
  check();
  launch();
}

std::exception_ptr TrainReplicas::fail(std::exception_ptr e) {
  std::lock_guard<std::mutex> lock(fail_mu_);
  if (!first_error_) first_error_ = e;
  return first_error_;
}

void TrainReplicas::abort() noexcept {
  if (!group_) return;
  if (device_ == Device::cpu) {  // ThreadReducerGroup::abort is safe beside replicas in mean()
    aborted_.store(true);
    group_->abort();
    return;
  }
  std::unique_lock<std::shared_mutex> lock(abort_mu_);  // no launch in progress
  if (aborted_.exchange(true)) return;
  group_->abort();
}

void TrainReplicas::fail_and_rethrow(std::exception_ptr e) {
  const std::exception_ptr first = fail(e);
  abort();
  try {
    join();
  } catch (...) {
  }
  std::rethrow_exception(first);
}

void TrainReplicas::join() {
  for (std::thread& t : threads_)
    if (t.joinable()) t.join();
  std::lock_guard<std::mutex> lock(fail_mu_);
  if (first_error_) std::rethrow_exception(first_error_);
}

}  // namespace dgcs::cli
