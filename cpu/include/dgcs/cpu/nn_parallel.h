// The reference ops' threads (docs/nn.md, "Threads"): one process-wide pool, `parallel_for` over
// a range cut into fixed contiguous chunks. The ops use it only where every output element is
// computed by one task in the same order as the serial loop (over the batch, or over output
// channels with the batch in order inside), so the results are bit-identical for every thread
// count; the thread count changes only the speed.
#pragma once

#include <cstdint>
#include <functional>

namespace dgcs::cpu::nn {

// Threads the ops may use (>= 1; 1: everything on the calling thread, the default). Values above
// 256 are clamped. Not to be called while another thread is inside an op.
void set_num_threads(int threads);
int num_threads();

// Runs f(begin, end) over [0, n) cut into at most num_threads() contiguous chunks of at least
// `grain` indices (the chunks may run on different threads, in any order). A call made while the
// pool is busy (from another thread, or from inside f) runs serially on the calling thread.
// An exception thrown by f is rethrown here (the first one) after every chunk has finished.
void parallel_for(std::int64_t n, std::int64_t grain, const std::function<void(std::int64_t, std::int64_t)>& f);

}  // namespace dgcs::cpu::nn
