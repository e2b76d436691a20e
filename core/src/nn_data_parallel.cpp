// ThreadReducerGroup and local_batch (dgcs/nn/data_parallel.h).
#include "dgcs/nn/data_parallel.h"

#include <string>

#include "dgcs/error.h"

namespace dgcs::nn {

int local_batch(int batch, const Replica& replica) {
  const int n = replica.world();
  DGCS_CHECK(n >= 1, "data parallel: the replica count must be >= 1");
  DGCS_CHECK(batch % n == 0, "data parallel: batch " + std::to_string(batch) + " does not split over " + std::to_string(n) +
                                 " replicas (it must be a multiple of the replica count)");
  return batch / n;
}

class ThreadReducerGroup::Member final : public GradientReducer {
 public:
  Member(ThreadReducerGroup& g, int rank) : g_(g), rank_(rank) {}
  int world() const override { return g_.world_; }
  int rank() const override { return rank_; }
  // Publish buf; barrier; every replica sums all buffers in rank order into its scratch; barrier
  // (nobody writes its buf before all have read it); copy back. The same bits on every replica.
  void mean(float* buf, std::int64_t n, Stream) override {
    DGCS_CHECK(n >= 0 && (buf != nullptr || n == 0), "ThreadReducerGroup: mean of a null buffer");
    {
      std::lock_guard<std::mutex> lock(g_.mu_);
      g_.bufs_[std::size_t(rank_)] = buf;
      g_.sizes_[std::size_t(rank_)] = n;
    }
    g_.barrier();
    for (int r = 0; r < g_.world_; ++r)
      if (g_.sizes_[std::size_t(r)] != n) {
        g_.abort();  // the others would wait at the next barrier
        throw Error("ThreadReducerGroup: replica " + std::to_string(r) + " averages " + std::to_string(g_.sizes_[std::size_t(r)]) +
                    " values, replica " + std::to_string(rank_) + " " + std::to_string(n));
      }
    scratch_.assign(std::size_t(n), 0.f);
    for (int r = 0; r < g_.world_; ++r) {
      const float* b = g_.bufs_[std::size_t(r)];
      for (std::int64_t i = 0; i < n; ++i) scratch_[std::size_t(i)] += b[i];
    }
    const float w = float(g_.world_);
    for (std::int64_t i = 0; i < n; ++i) scratch_[std::size_t(i)] /= w;
    g_.barrier();
    for (std::int64_t i = 0; i < n; ++i) buf[i] = scratch_[std::size_t(i)];
  }

 private:
  ThreadReducerGroup& g_;
  int rank_;
  std::vector<float> scratch_;
};

ThreadReducerGroup::ThreadReducerGroup(int world) : world_(world) {
  DGCS_CHECK(world >= 1, "ThreadReducerGroup: world must be >= 1, got " + std::to_string(world));
  bufs_.assign(std::size_t(world), nullptr);
  sizes_.assign(std::size_t(world), 0);
  for (int r = 0; r < world; ++r) members_.push_back(std::make_unique<Member>(*this, r));
}
ThreadReducerGroup::~ThreadReducerGroup() = default;

GradientReducer& ThreadReducerGroup::reducer(int rank) {
  DGCS_CHECK(rank >= 0 && rank < world_, "ThreadReducerGroup: rank " + std::to_string(rank) + " out of 0 .. " + std::to_string(world_ - 1));
  return *members_[std::size_t(rank)];
}

void ThreadReducerGroup::abort() noexcept {
  std::lock_guard<std::mutex> lock(mu_);
  aborted_ = true;
  cv_.notify_all();
}

void ThreadReducerGroup::barrier() {
  std::unique_lock<std::mutex> lock(mu_);
  DGCS_CHECK(!aborted_, "ThreadReducerGroup: another replica failed (the group was aborted)");
  const std::uint64_t gen = generation_;
  if (++arrived_ == world_) {
    arrived_ = 0;
    ++generation_;
    cv_.notify_all();
    return;
  }
  cv_.wait(lock, [&] { return generation_ != gen || aborted_; });
  DGCS_CHECK(generation_ != gen, "ThreadReducerGroup: another replica failed (the group was aborted)");
}

}  // namespace dgcs::nn
