// `--projector ipopt|batched|auto` of `dgcs solve` and `dgcs sample --project` (docs/solve-format.md,
// "Batched projector"): ipopt the worker-process pool (the default), batched the batched
// projector on `workers` threads, auto batched then the Ipopt pool on what it leaves uncertified
// (project_hybrid). Every result is certified by check_violation either way.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "dgcs/problem/problem.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/projector.h"

namespace dgcs::cli {

const std::vector<std::string>& projector_names();  // {"ipopt", "batched", "auto"}
// Throws UsageError listing the names for an unknown one.
void require_projector(const std::string& name);

// Runs the named projector; *paths counts the path each result took ("ipopt", "batched",
// "batched+ipopt"), *stats the pool's (zero workers when no pool ran).
std::vector<ProjectionResult> run_projector(const std::string& name, const Problem& problem,
                                            const std::vector<std::vector<double>>& seeds,
                                            const ProjectionOptions& options, int workers, PoolStats* stats,
                                            std::map<std::string, int>* paths);

}  // namespace dgcs::cli
