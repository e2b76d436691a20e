#include "projection_npz.h"

#include <cmath>
#include <cstdint>

#include "dgcs/error.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/scene_json.h"

namespace dgcs::cli {

using nlohmann::json;

void save_projection_npz(const std::string& path, const Problem& problem, const Scene& scene,
                         const std::vector<std::vector<double>>& seeds, const std::vector<ProjectionResult>& results,
                         const json& summary) {
  DGCS_CHECK(seeds.size() == results.size(), "save_projection_npz: one result per seed");
  const size_t N = seeds.size(), dim = size_t(problem.num_variables());
  std::vector<double> seeds_flat, x_flat, wall, viol, objective;
  std::vector<std::uint8_t> feasible;
  std::vector<std::int32_t> status, iterations;
  json errors = json::array();
  for (size_t i = 0; i < N; ++i) {
    const auto& r = results[i];
    seeds_flat.insert(seeds_flat.end(), seeds[i].begin(), seeds[i].end());
    std::vector<double> x = r.x;
    x.resize(dim, std::nan(""));
    x_flat.insert(x_flat.end(), x.begin(), x.end());
    wall.push_back(r.wall_ms);
    viol.push_back(r.max_violation);
    objective.push_back(r.objective);
    feasible.push_back(r.feasible ? 1 : 0);
    status.push_back(r.status);
    iterations.push_back(r.iterations);
    errors.push_back(r.error);
  }
  json layout = {{"task", problem.task()}, {"n", dim}, {"variables", json::array()}};
  std::vector<std::int32_t> offsets, sizes;
  for (const auto& v : problem.variables()) {
    layout["variables"].push_back({{"name", v.name}, {"kind", v.kind}, {"meaning", v.meaning}, {"offset", v.offset}, {"size", v.size}});
    offsets.push_back(v.offset);
    sizes.push_back(v.size);
  }
  json status_names = json::object();
  for (const auto& r : results) status_names[std::to_string(r.status)] = r.status_name();
  layout["status_names"] = status_names;
  const std::string layout_s = layout.dump(), errors_s = errors.dump(), summary_s = summary.dump(2),
                    scene_s = scene_to_json(scene);
  auto bytes = [](const std::string& s) { return static_cast<const void*>(s.data()); };
  const size_t V = offsets.size();
  save_npz(path, {{"seeds", NpyDtype::kFloat64, {N, dim}, seeds_flat.data()},
                  {"x", NpyDtype::kFloat64, {N, dim}, x_flat.data()},
                  {"feasible", NpyDtype::kUInt8, {N}, feasible.data()},
                  {"status", NpyDtype::kInt32, {N}, status.data()},
                  {"iterations", NpyDtype::kInt32, {N}, iterations.data()},
                  {"wall_ms", NpyDtype::kFloat64, {N}, wall.data()},
                  {"max_violation", NpyDtype::kFloat64, {N}, viol.data()},
                  {"objective", NpyDtype::kFloat64, {N}, objective.data()},
                  {"var_offsets", NpyDtype::kInt32, {V}, offsets.data()},
                  {"var_sizes", NpyDtype::kInt32, {V}, sizes.data()},
                  {"layout", NpyDtype::kUInt8, {layout_s.size()}, bytes(layout_s)},
                  {"errors", NpyDtype::kUInt8, {errors_s.size()}, bytes(errors_s)},
                  {"summary", NpyDtype::kUInt8, {summary_s.size()}, bytes(summary_s)},
                  {"scene", NpyDtype::kUInt8, {scene_s.size()}, bytes(scene_s)}});
}

}  // namespace dgcs::cli
