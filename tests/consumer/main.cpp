// Calls real dgcs code through the installed headers and libraries; exits 0 when all is well.
#include <cstdio>
#include <string>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/math/philox.h"
#if defined(CONSUMER_HAS_KERNELS)
#include "dgcs/cuda/device.h"
#endif

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer SCRATCH_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];

  dgcs::PhiloxStream rng(7, 1);
  const double u0 = rng.uniform(), u1 = rng.uniform();
  if (!(u0 >= 0 && u0 < 1) || u0 != dgcs::philox_uniform_at(7, 1, 0) || u1 != dgcs::philox_uniform_at(7, 1, 1)) {
    std::fprintf(stderr, "consumer: Philox disagrees with itself\n");
    return 1;
  }

  const std::string path = dir + "/hello.txt", text = "dgcs " + std::to_string(u0) + "\n";
  dgcs::write_file_atomic(path, text);  // defined in libdgcs_core
  if (dgcs::read_file(path) != text) {
    std::fprintf(stderr, "consumer: read back something else\n");
    return 1;
  }

  try {
    dgcs::write_file_atomic(dir + "/no/such/dir/x.txt", "x");
    std::fprintf(stderr, "consumer: writing into a missing folder did not throw\n");
    return 1;
  } catch (const dgcs::Error& e) {
    std::printf("consumer: dgcs::Error as expected: %s\n", e.what());
  }

#if defined(CONSUMER_HAS_KERNELS)
  std::printf("consumer: %d CUDA device(s)\n", dgcs::cuda::cuda_device_count());
#endif
  std::printf("consumer: ok (u0 = %.17g)\n", u0);
  return 0;
}
