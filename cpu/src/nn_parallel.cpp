#include "dgcs/cpu/nn_parallel.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace dgcs::cpu::nn {

namespace {

thread_local bool t_inside = false;  // this thread is running a chunk (nested calls run serially)

struct Inside {
  Inside() { t_inside = true; }
  ~Inside() { t_inside = false; }
};

// Workers 1 .. T-1 wait for a job (a generation number); the caller runs chunk 0 itself.
class Pool {
 public:
  ~Pool() { resize(1); }

  void resize(int threads) {
    threads = std::max(1, std::min(256, threads));
    std::lock_guard<std::mutex> busy(run_mu_);
    if (threads == int(workers_.size()) + 1) return;
    {
      std::lock_guard<std::mutex> l(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    for (std::thread& t : workers_) t.join();
    workers_.clear();
    stop_ = false;
    // a new worker has seen every earlier job (else it would take a finished one for new)
    const std::uint64_t now = generation_;
    for (int i = 1; i < threads; ++i) workers_.emplace_back([this, i, now] { loop(i, now); });
    threads_.store(threads);
  }
  int threads() const { return threads_.load(); }

  void run(std::int64_t n, std::int64_t grain, const std::function<void(std::int64_t, std::int64_t)>& f) {
    if (n <= 0) return;
    grain = std::max<std::int64_t>(1, grain);
    const std::int64_t chunks = std::min<std::int64_t>(threads_.load(), (n + grain - 1) / grain);
    if (chunks <= 1 || t_inside) {
      f(0, n);
      return;
    }
    std::unique_lock<std::mutex> busy(run_mu_, std::try_to_lock);
    if (!busy.owns_lock()) {
      f(0, n);
      return;
    }
    {
      std::lock_guard<std::mutex> l(mu_);
      f_ = &f;
      n_ = n;
      chunks_ = chunks;
      pending_ = int(chunks) - 1;
      error_ = nullptr;
      ++generation_;
    }
    cv_.notify_all();
    std::exception_ptr mine;
    try {
      call(0);
    } catch (...) {
      mine = std::current_exception();
    }
    std::unique_lock<std::mutex> l(mu_);
    done_cv_.wait(l, [this] { return pending_ == 0; });
    f_ = nullptr;
    if (mine) std::rethrow_exception(mine);
    if (error_) std::rethrow_exception(error_);
  }

 private:
  // Chunk c of [0, n) in `chunks` near-equal contiguous pieces.
  void call(std::int64_t c) {
    const std::int64_t b = n_ * c / chunks_, e = n_ * (c + 1) / chunks_;
    if (b < e) {
      Inside in;
      (*f_)(b, e);
    }
  }

  void loop(int index, std::uint64_t seen) {
    for (;;) {
      {
        std::unique_lock<std::mutex> l(mu_);
        cv_.wait(l, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        if (index >= chunks_) continue;
      }
      std::exception_ptr err;
      try {
        call(index);
      } catch (...) {
        err = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> l(mu_);
        if (err && !error_) error_ = err;
        if (--pending_ == 0) done_cv_.notify_one();
      }
    }
  }

  std::mutex run_mu_;  // one parallel_for at a time
  std::mutex mu_;
  std::condition_variable cv_, done_cv_;
  std::vector<std::thread> workers_;
  std::atomic<int> threads_{1};
  bool stop_ = false;
  std::uint64_t generation_ = 0;
  const std::function<void(std::int64_t, std::int64_t)>* f_ = nullptr;
  std::int64_t n_ = 0, chunks_ = 0;
  int pending_ = 0;
  std::exception_ptr error_;
};

Pool& pool() {
  static Pool p;
  return p;
}

}  // namespace

void set_num_threads(int threads) { pool().resize(threads); }
int num_threads() { return pool().threads(); }

void parallel_for(std::int64_t n, std::int64_t grain, const std::function<void(std::int64_t, std::int64_t)>& f) {
  pool().run(n, grain, f);
}

}  // namespace dgcs::cpu::nn
