// libdgcs_rusage_thread.so: answers getrusage(RUSAGE_SELF) for the calling thread only
// (RUSAGE_THREAD). Ipopt 3.11 times every phase with getrusage(RUSAGE_SELF), which sums over
// all threads under a process-wide lock; with many solves on threads that serializes them.
// Opt-in (LD_PRELOAD, or link it before libc) for processes that run project_all_threads: it
// changes what getrusage(RUSAGE_SELF) means for the whole process.
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

extern "C" int getrusage(int who, struct rusage* usage) {
  if (who == RUSAGE_SELF) who = RUSAGE_THREAD;
  return int(syscall(SYS_getrusage, who, usage));
}
