// The .npz that `dgcs solve` and `dgcs sample` write (docs/solve-format.md): seeds, results,
// status, timings, the variable layout, the summary and the scene. One writer for both.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dgcs/problem/problem.h"
#include "dgcs/projection/projector.h"
#include "dgcs/scene.h"

namespace dgcs::cli {

// Writes `path` atomically; results[i] belongs to seeds[i] (a result's x shorter than the
// problem's variables is padded with NaN).
void save_projection_npz(const std::string& path, const Problem& problem, const Scene& scene,
                         const std::vector<std::vector<double>>& seeds, const std::vector<ProjectionResult>& results,
                         const nlohmann::json& summary);

}  // namespace dgcs::cli
