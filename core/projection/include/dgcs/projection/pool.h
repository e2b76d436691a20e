// Many projections in parallel, crash-free: a pool of single-threaded WORKER PROCESSES.
//
// Why processes: Debian's Ipopt 3.11.9 with MUMPS 5.5 crashes when two solves share a process
// (../shared/DESIGN.md, "Facts measured"), and Ipopt 3.11's timers (getrusage(RUSAGE_SELF))
// serialize threads; separate processes have neither problem.
//
// How: project_all() forks `workers` children (fork() copies the Problem and the seeds, so any
// Problem works, nothing is serialized but seed indices and results). Each child owns one Ipopt
// (a Projector) and runs a work queue over a Unix socket: the parent sends a seed index, the child
// solves it and sends the result back (binary), the parent sends the next index. Therefore:
//   - a worker that dies (a signal, an exit) loses only the seed it was on: that seed is reported
//     with status kStatusWorkerCrashed and error "worker crashed (signal N)", a fresh worker takes
//     its place and the queue goes on;
//   - a watchdog in the parent kills (SIGKILL) a worker whose current solve runs past
//     PoolOptions::watchdog_ms; the seed gets kStatusWatchdogKilled;
//   - results are bit-identical to a serial run with the same seeds: each solve is deterministic
//     (single-threaded Ipopt, an algorithm built afresh per solve), whichever worker runs it.
// Only wall_ms differs between runs.
//
// Caveat: fork() in a multi-threaded process copies only the calling thread; call project_all
// from a process whose other threads hold no locks the children need (malloc is fine with glibc).
#pragma once

#include <vector>

#include "dgcs/problem/problem.h"
#include "dgcs/projection/projector.h"

namespace dgcs {

struct PoolOptions {
  // Worker processes. 0: no processes, every seed solved in this process one after the other
  // (no crash isolation). < 0: one per online CPU.
  int workers = -1;
  // Kill a worker whose current solve has run this long [ms]. 0: automatic, 4 x the solve's
  // time budget + 2000 ms (no watchdog when the options have no time budget). < 0: never.
  double watchdog_ms = 0;
  // > 0: stop once this many feasible results are in (a user who wants the first solution of an
  // instance fast). Busy workers are killed; every seed not finished by then, started or not, gets
  // kStatusCancelled (x = the seed). Which seeds finish first depends on timing, so with it the
  // results are no longer those of a serial run. 0: project every seed.
  int stop_after_feasible = 0;
};

struct PoolStats {
  int workers = 0;            // worker processes used at once (0: in-process)
  int workers_started = 0;    // including replacements of crashed / killed ones
  int crashed = 0;            // seeds lost to a dying worker
  int watchdog_killed = 0;    // seeds whose worker the watchdog killed
  double wall_ms = 0;         // the whole call
  double first_feasible_ms = -1;  // from the call's start to the first feasible result in (-1: none)
  int cancelled = 0;          // seeds left unfinished by stop_after_feasible
};

// A seed left unfinished because `stop_after_feasible` feasible results were in: kStatusCancelled,
// x = the seed, not feasible (the pool's, and the hybrid's when its batched half certified enough).
ProjectionResult cancelled_result(const std::vector<double>& seed, int stop_after_feasible, double wall_ms = 0);

// Results in the order of `seeds`. Throws dgcs::Error only for invalid options or when no worker
// process can be started at all; every per-seed failure is a result.
std::vector<ProjectionResult> project_all(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                          const ProjectionOptions& options, const PoolOptions& pool = {},
                                          PoolStats* stats = nullptr);

// Seeds of several problems in one pool (e.g. many instances, a few seeds each): seed i is
// projected onto problems[problem_of[i]]. Same guarantees as above. Throws dgcs::Error when
// problem_of does not match the seeds or names a missing problem.
std::vector<ProjectionResult> project_all(const std::vector<const Problem*>& problems, const std::vector<int>& problem_of,
                                          const std::vector<std::vector<double>>& seeds,
                                          const ProjectionOptions& options, const PoolOptions& pool = {},
                                          PoolStats* stats = nullptr);

// Convenience: project_all with PoolOptions{workers}.
inline std::vector<ProjectionResult> project_all(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                                 int workers, const ProjectionOptions& options) {
  PoolOptions p;
  p.workers = workers;
  return project_all(problem, seeds, options, p);
}

int online_cpus();

// The alternative to processes: `threads` threads of this process, one Projector each, a shared
// work queue; results in the order of `seeds` and bit-identical to a serial run. Only with
// linear_solver "dense" (MUMPS is not thread-safe: refused). No crash isolation: a crash in one
// solve ends the process. Ipopt 3.11's timers call getrusage(RUSAGE_SELF), which the kernel
// serializes across threads; linking or preloading libdgcs_rusage_thread.so answers those calls
// per thread (RUSAGE_THREAD). bench/bench_projection measures both against worker processes.
std::vector<ProjectionResult> project_all_threads(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                                  const ProjectionOptions& options, int threads);

}  // namespace dgcs
