#include "dgcs/dataset/dataset_reader.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "dataset_internal.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/scene_json.h"

namespace dgcs {

namespace fs = std::filesystem;
using nlohmann::json;

std::string dataset_shard_base(const std::string& dir, const std::string& split, int shard) {
  return dataset_detail::shard_base(dir, split, shard);
}

std::vector<Scene> read_shard_scenes(const std::string& base, long long count) {
  const std::string path = base + ".scenes.json";
  json scenes_j;
  try {
    scenes_j = json::parse(read_file(path));
  } catch (const json::exception& e) {
    throw Error(path + ": not JSON (" + e.what() + ")");
  }
  if (!scenes_j.is_array() || (long long)scenes_j.size() != count)
    throw Error(path + ": " + std::to_string(scenes_j.is_array() ? scenes_j.size() : 0) + " scenes, the record says " +
                std::to_string(count));
  std::vector<Scene> scenes;
  for (size_t i = 0; i < scenes_j.size(); ++i) {
    try {
      scenes.push_back(parse_scene_json(scenes_j[i].dump()));
    } catch (const Error& e) {
      throw Error(path + ": scene " + std::to_string(i) + ": " + e.what());
    }
  }
  return scenes;
}

DatasetSplitRows read_dataset_split(const std::string& dir, const std::string& split) {
  if (split != "train" && split != "test") throw Error("read_dataset_split: split must be train or test, got '" + split + "'");
  const fs::path mpath = fs::path(dir) / "manifest.json";
  if (!fs::exists(mpath)) throw Error("'" + dir + "' holds no manifest.json: not a dgcs dataset");
  DatasetSplitRows out;
  json manifest;
  try {
    manifest = json::parse(read_file(mpath.string()));
    out.spec = dataset_detail::spec_from_json(manifest.at("spec"));
    (void)manifest.value("complete", false);
  } catch (const json::exception& e) {
    throw Error(mpath.string() + ": unreadable manifest (" + e.what() + ")");
  }
  if (!manifest.value("complete", false))
    throw Error(mpath.string() + ": the dataset is incomplete; run `dgcs dataset generate` again with its arguments");
  out.task = out.spec.task;
  // the shards of the split, in order, covering its instances without gap or overlap
  struct ShardRef { int shard; long long first, count; };
  std::vector<ShardRef> shards;
  try {
    for (const auto& r : manifest.at("shards"))
      if (r.at("split").get<std::string>() == split)
        shards.push_back({r.at("shard").get<int>(), r.at("first_instance").get<long long>(), r.at("instances").get<long long>()});
  } catch (const json::exception& e) {
    throw Error(mpath.string() + ": a malformed shard list (" + e.what() + ")");
  }
  std::sort(shards.begin(), shards.end(), [](const ShardRef& a, const ShardRef& b) { return a.shard < b.shard; });
  const long long want = split == "train" ? out.spec.problems : out.spec.test_problems;
  long long covered = 0;
  for (size_t k = 0; k < shards.size(); ++k) {
    if (shards[k].shard != int(k) || shards[k].first != covered || shards[k].count < 0)
      throw Error(mpath.string() + ": the " + split + " shards do not cover its instances in order (shard " +
                  std::to_string(shards[k].shard) + " starts at instance " + std::to_string(shards[k].first) +
                  ", expected shard " + std::to_string(k) + " at " + std::to_string(covered) + ")");
    covered += shards[k].count;
  }
  if (covered != want)
    throw Error(mpath.string() + ": its " + split + " shards hold " + std::to_string(covered) + " instances, the spec " +
                std::to_string(want) + ": incomplete or damaged");
  for (const ShardRef& ref : shards) {
    const int shard = ref.shard;
    const std::string why = verify_shard(dir, split, shard);
    if (!why.empty()) throw Error(dir + ": " + split + " shard " + std::to_string(shard) + " fails its checks: " + why);
    const std::string base = dataset_shard_base(dir, split, shard);
    const long long first = ref.first, count = ref.count;
    const int row0 = int(out.scenes.size());
    for (Scene& sc : read_shard_scenes(base, count)) out.scenes.push_back(std::move(sc));
    const std::string zpath = base + ".solutions.npz";
    const NpzFile z = read_npz(zpath);
    const auto inst = npz_values<std::int32_t>(z, "instance", {kNpyAnyExtent});
    const std::int64_t rows = std::int64_t(inst.size());
    std::vector<std::size_t> xshape;
    const auto xv = npz_values<double>(z, "x", {rows, kNpyAnyExtent}, &xshape);
    const auto mode = npz_values<std::int32_t>(z, "mode", {rows});
    const int dim = int(xshape[1]);
    if (out.dim && dim != out.dim) throw Error(zpath + ": " + std::to_string(dim) + " values a solution, other shards " + std::to_string(out.dim));
    out.dim = dim;
    for (size_t i = 0; i < inst.size(); ++i) {
      if (inst[i] < first || inst[i] >= first + count)
        throw Error(zpath + ": instance index " + std::to_string(inst[i]) + " is outside the shard");
      std::vector<double> row(xv.begin() + std::ptrdiff_t(i) * dim, xv.begin() + std::ptrdiff_t(i + 1) * dim);
      for (double v : row)
        if (!std::isfinite(v)) throw Error(zpath + ": solution " + std::to_string(i) + " has a non-finite value");
      out.x.push_back(std::move(row));
      out.instance.push_back(row0 + int(inst[i] - first));
      out.mode.push_back(mode[i]);
    }
  }
  return out;
}

}  // namespace dgcs
