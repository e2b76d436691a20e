// `dgcs dataset inspect`: verifies every shard against its record and the manifest, re-evaluates
// every solution with check_violation, and summarizes.
#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <set>

#include "dataset_internal.h"
#include "dgcs/dataset/sha256.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/scenes/task.h"

namespace dgcs {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace dataset_detail;

namespace {

json dist(std::vector<long long> v) {
  if (v.empty()) return {{"min", 0}, {"median", 0}, {"max", 0}};
  std::sort(v.begin(), v.end());
  return {{"min", v.front()}, {"median", v[(v.size() - 1) / 2]}, {"max", v.back()}};
}

}  // namespace

std::string inspect_dataset_json(const std::string& dir) {
  const fs::path mpath = fs::path(dir) / "manifest.json";
  if (!fs::exists(mpath)) throw Error("'" + dir + "' holds no manifest.json: not a dgcs dataset");
  json manifest;
  try {
    manifest = json::parse(read_file(mpath.string()));
  } catch (const json::exception& e) {
    throw Error(mpath.string() + ": unreadable manifest (" + e.what() + ")");
  }
  const DatasetSpec spec = spec_from_json(manifest.at("spec"));
  const auto shards = all_shards(spec);
  if (!manifest.value("complete", false)) {
    throw Error("'" + dir + "' is incomplete (the generation has not finished: " +
                std::to_string(manifest.at("shards").size()) + " of " + std::to_string(shards.size()) +
                " shards in the manifest); run `dgcs dataset generate` again with the same arguments to finish it");
  }
  std::map<std::string, json> listed;
  for (const auto& r : manifest.at("shards")) listed[r.at("split").get<std::string>() + "/" + std::to_string(r.at("shard").get<int>())] = r;

  json out = {{"dir", dir}, {"spec", manifest.at("spec")}, {"dgcs_version", manifest.value("dgcs_version", "")}};
  double max_violation = 0, wall_ms = 0, projection_ms = 0, seed_ms = 0;
  for (const std::string split : {"train", "test"}) {
    std::vector<long long> per_instance, attempts_v;
    std::map<int, long long> by_mode;
    std::map<int, long long> by_seed_mode;
    long long instances = 0, solutions = 0, attempts = 0, nshards = 0, modes_hit_sum = 0;
    double split_max_violation = 0;
    for (const auto& id : shards) {
      if (id.split != split) continue;
      ++nshards;
      const std::string key = split + "/" + std::to_string(id.shard);
      std::string why;
      const json rec = read_record(dir, id, spec, &why);
      if (rec.is_null()) throw Error("shard " + key + " is damaged and must not be used: " + why +
                                     " (run `dgcs dataset generate` again with the same arguments to regenerate it)");
      if (!listed.count(key) || listed[key].at("files") != rec.at("files"))
        throw Error("shard " + key + ": its record does not match the manifest's checksums (damaged or replaced)");
      const std::string base = shard_base(dir, split, id.shard);
      const NpzFile z = read_npz(base + ".solutions.npz");
      const auto inst = npz_values<std::int32_t>(z, "instance", {kNpyAnyExtent});
      const std::int64_t rows = std::int64_t(inst.size());
      const auto x = npz_values<double>(z, "x", {rows, kNpyAnyExtent});
      const auto mode = npz_values<std::int32_t>(z, "mode", {rows});
      const auto seed_mode = npz_values<std::int32_t>(z, "seed_mode", {rows});
      const auto nsol = npz_values<std::int32_t>(z, "n_solutions", {kNpyAnyExtent});
      const auto att = npz_values<std::int32_t>(z, "attempts", {std::int64_t(nsol.size())});
      const auto scenes_j = json::parse(read_file(base + ".scenes.json"));
      if ((long long)scenes_j.size() != id.count || (long long)nsol.size() != id.count)
        throw Error(base + ": holds " + std::to_string(scenes_j.size()) + " scenes, expected " + std::to_string(id.count));
      std::vector<std::unique_ptr<Problem>> problems;
      for (const auto& sj : scenes_j) problems.push_back(task_spec(spec.task).make_problem(parse_scene_json(sj.dump())));
      const size_t dim = problems.empty() ? 0 : size_t(problems[0]->num_variables());
      if (x.size() != inst.size() * dim) throw Error(base + ".solutions.npz: x has the wrong shape");
      for (size_t s = 0; s < inst.size(); ++s) {
        const long long k = inst[s] - id.first;
        if (k < 0 || k >= id.count) throw Error(base + ".solutions.npz: instance index out of the shard");
        const double v = check_violation(*problems[size_t(k)], x.data() + s * dim).max_violation();
        split_max_violation = std::max(split_max_violation, v);
        ++by_mode[mode[s]];
        ++by_seed_mode[seed_mode[s]];
      }
      for (size_t k = 0; k < nsol.size(); ++k) {
        per_instance.push_back(nsol[k]);
        attempts_v.push_back(att[k]);
        attempts += att[k];
        solutions += nsol[k];
      }
      // modes reached per instance
      std::map<int, std::set<int>> modes_of;
      for (size_t s = 0; s < inst.size(); ++s) modes_of[inst[s]].insert(mode[s]);
      for (const auto& [k, m] : modes_of) modes_hit_sum += (long long)m.size();
      instances += id.count;
      const json st = json::parse(read_file(base + ".stats.json"));
      wall_ms += st.value("wall_ms", 0.0);
      projection_ms += st.value("projection_ms", 0.0);
      seed_ms += st.value("seed_ms", 0.0);
    }
    json modes = json::object(), seed_modes = json::object();
    const TaskSpec& task = task_spec(spec.task);
    for (const auto& [c, n] : by_mode) modes[task.mode_label(c)] = n;
    for (const auto& [c, n] : by_seed_mode) seed_modes[task.mode_label(c)] = n;
    out[split] = {{"shards", nshards},
                  {"instances", instances},
                  {"solutions", solutions},
                  {"attempts", attempts},
                  {"success_rate", attempts ? double(solutions) / double(attempts) : 0.0},
                  {"solutions_per_instance", dist(per_instance)},
                  {"attempts_per_instance", dist(attempts_v)},
                  {"instances_short", std::count_if(per_instance.begin(), per_instance.end(), [&](long long n) {
                     return n < (split == "test" ? spec.test_solutions : spec.solutions);
                   })},
                  {"mean_modes_per_instance", instances ? double(modes_hit_sum) / double(instances) : 0.0},
                  {"mode_counts", modes},
                  {"seed_mode_counts", seed_modes},
                  {"max_violation", split_max_violation}};
    max_violation = std::max(max_violation, split_max_violation);
  }
  out["max_violation"] = max_violation;
  out["feasibility_tolerance"] = kFeasibilityTolerance;
  out["checksums"] = "ok";
  out["time"] = {{"shards_wall_s", wall_ms / 1000}, {"projection_s", projection_ms / 1000}, {"seed_sampling_s", seed_ms / 1000}};
  return out.dump(2);
}

}  // namespace dgcs
