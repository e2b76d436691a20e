// `--projector ipopt|batched|gpu|auto` of `dgcs solve` and `dgcs sample --project`
// (docs/solve-format.md, "Batched projector"): ipopt the worker-process pool (the default),
// batched the batched projector on `workers` CPU threads, gpu the batched projector on the GPU
// then the Ipopt pool on what it leaves uncertified (dgcs::cuda::project_hybrid; an error where
// the build has no CUDA or no device is present), auto the same hybrid on the GPU where one is
// usable, else on CPU threads (project_hybrid). Every result is certified by check_violation on
// the host either way.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dgcs/dataset/dataset.h"
#include "dgcs/problem/problem.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/projector.h"

namespace dgcs::cli {

const std::vector<std::string>& projector_names();  // {"ipopt", "batched", "gpu", "auto"}
// Whether this build has CUDA and a CUDA device is present (auto then projects on the GPU).
bool gpu_projector_usable();
// Throws UsageError listing the names for an unknown one.
void require_projector(const std::string& name);

// Runs the named projector; *paths counts the path each result took ("ipopt", "batched",
// "batched+ipopt", "cancelled", or on the GPU "gpu", "gpu+ipopt"), *stats the pool's (zero
// workers when no pool ran). stop_after_feasible > 0 (`--stop-after K`; ipopt, gpu and auto, not
// batched, which gives every result at once): return once K feasible results are in, the rest
// Cancelled (PoolOptions::stop_after_feasible; for gpu and auto, project_hybrid_from: the pool
// does not run when the batched half certified K). stats->first_feasible_ms: the pool's; for
// batched the call's wall time when any result is feasible (its results come together); for gpu
// and auto the batched half's time when it certified any, else that plus the pool's.
// gpus > 1: the GPU part of gpu (and of auto where it runs on the GPU) split over that many GPUs
// (cuda::project_hybrid_on_gpus); the other projectors ignore it.
std::vector<ProjectionResult> run_projector(const std::string& name, const Problem& problem,
                                            const std::vector<std::vector<double>>& seeds,
                                            const ProjectionOptions& options, int workers, PoolStats* stats,
                                            std::map<std::string, int>* paths, int stop_after_feasible = 0, int gpus = 1);
// The dataset's "gpu" projector (dgcs/dataset/dataset.h ManyInstanceProjector): the GPU batched
// projector's thread kernel, default options, each call's seeds split over `gpus` GPUs
// (cuda::project_batched_on_gpus), certified on `host_threads` threads (< 1: all CPUs). Throws
// dgcs::Error where this build has no CUDA or no CUDA device is present.
ManyInstanceProjector gpu_dataset_projector(int gpus, int host_threads);
// Parses `--stop-after K` (absent: 0) and refuses it with a projector other than ipopt.
int parse_stop_after(const std::optional<std::string>& value, const std::string& projector);
// Throws UsageError unless 0 <= K <= 2^30 and (K == 0 or the projector is ipopt).
void require_stop_after_fits(long long stop_after_feasible, const std::string& projector);
// "first feasible result after 12.3 ms (from FROM)[; stopped after K feasible, N seed(s) cancelled]"
// (or "first feasible result: none", "; --stop-after K not reached"): the printed report line.
std::string first_feasible_line(double first_feasible_ms, const char* from, int stop_after, int cancelled);

}  // namespace dgcs::cli
