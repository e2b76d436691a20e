// Datasets of diverse solutions (paper, sections 6.2 and 6.3): for a task, N training instances
// with K feasible solutions each and a test set of instances with reference sets of R solutions,
// made by the task's diversity-by-design sampling sequence (TaskSpec::modes / mode_seed in
// scenes/include/dgcs/scenes/task.h) and the full
// projection (pool.h). Written in shards, each committed atomically with SHA-256 checksums,
// resumable after a kill at any moment, optionally sharded over MPI ranks.
// The format, the seeds and the sequence: docs/dataset-format.md.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dgcs/projection/projector.h"  // ProjectionResult

namespace dgcs {

class Problem;

// What the dataset IS: every field here is stored in the manifest and must match on resume.
struct DatasetSpec {
  std::string task = "pick-place";
  long long problems = 4000;        // training instances
  long long solutions = 1;          // feasible solutions kept per training instance (K)
  long long test_problems = 30;     // test instances
  long long test_solutions = 1000;  // reference-set size per test instance (R)
  std::uint64_t seed = 0;           // S: scene seeds S * 2^32 + i (train), S * 2^32 + 2^31 + i (test)
  int shard_size = 64;              // instances per shard
  long long max_attempts = 0;       // attempt cap per instance; 0: 4 x solutions + 16 (batched, gpu: 8 K + 32)
  int max_iter = 300;               // Ipopt max_iter (no wall-clock budget: reproducible)
  // The scene preset (TaskSpec::sample_scene): "hard" (default) or "easy". A version-2 dataset
  // (before presets) reads as "easy".
  std::string difficulty = "hard";
  // How each attempt's seed is projected: "ipopt" (the default: the Ipopt pool, max_iter above),
  // "batched" (the batched projector on CPU threads, batched.h, its own defaults), "hybrid"
  // (batched, then the Ipopt pool on what it leaves), or "gpu" (the batched projector on the GPU,
  // its thread kernel, default options: DatasetRun::gpu_projector; a shard's instances in rounds).
  // The manifest records it when not "ipopt" (datasets from before the option read as "ipopt").
  // docs/dataset-format.md.
  std::string projector = "ipopt";
};

// Throws dgcs::Error unless `name` is a dataset projector (ipopt, batched, hybrid, gpu).
void require_dataset_projector(const std::string& name);

// Projects the seeds of several instances in one call, seed i onto *problems[instance[i]];
// results in the order of the seeds, each certified by check_violation (ProjectionResult::feasible).
// A seed's result must not depend on the other seeds of the call (the dataset's bytes would then
// depend on how attempts are batched).
using ManyInstanceProjector = std::function<std::vector<ProjectionResult>(
    const std::vector<const Problem*>& problems, const std::vector<int>& instance, const std::vector<std::vector<double>>& seeds)>;

// How it is made (not part of the identity: results do not depend on these).
struct DatasetRun {
  std::string out;                  // the dataset folder
  int workers = -1;                 // projection worker processes per rank (< 0: online CPUs)
  double watchdog_ms = 60000;       // a solve running longer is killed (counts as a failed attempt)
  int progress = -1;                // 1 bar, 0 plain log lines, -1 bar iff stderr is a terminal
  bool quiet = false;               // no progress output at all
  double progress_every_s = 5;      // plain log lines: at most one progress line this often
  // Part `part` of `parts` (`--part R/K`, no MPI needed: other machines, a job array): this run
  // takes the shards part, part + parts, ... of the list (as MPI rank `part` of `parts` would),
  // and writes the complete manifest only when every shard of the folder is then intact (the
  // other parts' shards copied in, or made in the same folder); otherwise it leaves the manifest
  // incomplete and reports the shards still missing. A later run without --part in the folder
  // holding every part's shards checks them all and completes the dataset. Not under mpirun.
  int part = 0, parts = 1;
  // Test hook: called after each committed shard (split, shard index).
  std::function<void(const std::string&, int)> on_shard;
  // A shard's instances in rounds (`--rounds`, "batched" only): each round projects the next
  // attempts of every unfinished instance of the shard in one call (the batched projector on
  // `workers` threads of this process), not one instance per worker process. The same bytes.
  // "gpu" always runs so.
  bool shard_rounds = false;
  // The projector of "gpu" (the app supplies dgcs::cuda's; generate refuses "gpu" without one).
  ManyInstanceProjector gpu_projector;
};

// The scene seed of instance i of "train" or "test".
std::uint64_t dataset_scene_seed(const DatasetSpec& spec, const std::string& split, long long i);
long long dataset_attempt_cap(const DatasetSpec& spec, const std::string& split);

struct GenerateSummary {
  int shards_total = 0, shards_done_before = 0, shards_made = 0, shards_regenerated = 0;
  long long instances = 0, solutions = 0, attempts = 0;
  double wall_s = 0;
  int ranks = 1;
  int shards_missing = 0;           // with --part: shards of other parts not (yet) in the folder
};

// Generates (or resumes) the dataset in run.out. Throws dgcs::Error when run.out holds a dataset
// of other arguments (naming them) or something that is not a dataset. Under `mpirun` (when
// built with MPI) the shards are split across the ranks; rank 0 writes the manifest.
GenerateSummary generate_dataset(const DatasetSpec& spec, const DatasetRun& run);

// One shard's files checked against its record: "" when intact, else what is wrong (names the file).
std::string verify_shard(const std::string& dir, const std::string& split, int shard);

// Everything `dgcs dataset inspect` reports, as JSON text (verifies every checksum; re-evaluates
// every solution with check_violation). Throws dgcs::Error naming the first corrupt/missing shard.
std::string inspect_dataset_json(const std::string& dir);

// Built with MPI? Then the mpiexec found at build time.
bool dataset_mpi_built();
std::string dataset_mpiexec();

}  // namespace dgcs
