// A dataset's split as training reads it (training_split.h).
#include "dgcs/dataset/training_split.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <utility>

#include <nlohmann/json.hpp>

#include "dataset_internal.h"
#include "dgcs/dataset/dataset_reader.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/scenes/object_frames.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tau.h"

namespace dgcs {

namespace fs = std::filesystem;
using nlohmann::json;

std::vector<DatasetShardInfo> DatasetInfo::shards_of(const std::string& split) const {
  std::vector<DatasetShardInfo> out;
  for (const DatasetShardInfo& s : shards)
    if (s.split == split) out.push_back(s);
  return out;
}

DatasetInfo read_dataset_info(const std::string& dir) {
  if (!fs::exists(dir)) throw Error("dataset '" + dir + "': no such folder");
  if (!fs::is_directory(dir)) throw Error("dataset '" + dir + "': not a folder (a dataset is a folder with a manifest.json)");
  DatasetInfo info;
  info.dir = dir;
  info.manifest_path = (fs::path(dir) / "manifest.json").string();
  const std::string& mpath = info.manifest_path;
  if (!fs::exists(mpath)) throw Error("dataset '" + dir + "': no manifest.json (not a dgcs dataset)");
  json m;
  try {
    m = json::parse(read_file(mpath));
  } catch (const json::exception& e) {
    throw Error(mpath + ": not JSON (" + e.what() + ")");
  }
  try {
    if (!m.is_object() || m.value("format", std::string()) != "dgcs-dataset") throw Error(mpath + ": not a dgcs dataset manifest");
    const json& spec = m.at("spec");
    const std::string task = spec.at("task").get<std::string>();
    try {
      task_spec(task);
    } catch (const Error& e) {
      throw Error(mpath + ": a dataset of task '" + task + "': " + e.what());
    }
    info.spec = dataset_detail::spec_from_json(spec);
    info.task = info.spec.task;
    info.complete = m.value("complete", false);
    for (const auto& r : m.at("shards"))
      info.shards.push_back({r.at("split").get<std::string>(), r.at("shard").get<int>(),
                             r.at("first_instance").get<std::int64_t>(), r.at("instances").get<std::int64_t>()});
  } catch (const json::exception& e) {
    throw Error(mpath + ": a malformed manifest (" + e.what() + ")");
  }
  // every listed shard is one of the spec's, once, where the spec puts it
  std::map<std::pair<std::string, int>, dataset_detail::ShardId> layout;
  for (const auto& id : dataset_detail::all_shards(info.spec)) layout[{id.split, id.shard}] = id;
  std::map<std::pair<std::string, int>, int> seen;
  for (const DatasetShardInfo& s : info.shards) {
    const std::string name = s.split + " shard " + std::to_string(s.shard);
    const auto it = layout.find({s.split, s.shard});
    if (it == layout.end()) throw Error(mpath + ": lists " + name + ", which its spec does not have");
    if (seen[{s.split, s.shard}]++) throw Error(mpath + ": lists " + name + " twice");
    if (s.first_instance != it->second.first || s.instances != it->second.count)
      throw Error(mpath + ": lists " + name + " with instances [" + std::to_string(s.first_instance) + ", " +
                  std::to_string(s.first_instance + s.instances) + "), its spec puts it at [" + std::to_string(it->second.first) +
                  ", " + std::to_string(it->second.first + it->second.count) + ")");
  }
  std::stable_sort(info.shards.begin(), info.shards.end(), [](const DatasetShardInfo& a, const DatasetShardInfo& b) {
    if (a.split != b.split) return a.split == "train";
    return a.shard < b.shard;
  });
  return info;
}

SplitData read_split(const DatasetInfo& info, const std::string& split) {
  if (split != "train" && split != "test") throw Error("read_split: split must be train or test, got '" + split + "'");
  const TaskSpec& task = task_spec(info.task);
  SplitData out;
  out.task = info.task;
  int task_dim = -1;  // the task's number of variables, from the first scene
  for (const DatasetShardInfo& s : info.shards_of(split)) {
    const std::string why = verify_shard(info.dir, split, s.shard);
    if (!why.empty()) throw Error(info.dir + ": " + split + " shard " + std::to_string(s.shard) + " fails its checksums: " + why);
    const std::string base = dataset_shard_base(info.dir, split, s.shard);
    const std::int64_t first = s.first_instance, count = s.instances;
    const std::int64_t row0 = out.instances();

    std::vector<Scene> scenes = read_shard_scenes(base, count);
    for (size_t i = 0; i < scenes.size(); ++i)
      if (scenes[i].task != info.task)
        throw Error(base + ".scenes.json: scene " + std::to_string(i) + " is of task '" + scenes[i].task + "', the dataset's is '" +
                    info.task + "'");
    if (task_dim < 0 && !scenes.empty()) task_dim = task.make_problem(scenes[0])->num_variables();

    const std::string tpath = base + ".tau.npy";
    const NpyArray ta = load_npy(tpath);
    const std::vector<std::size_t> tau_shape = {size_t(count), size_t(Tau::kChannels), size_t(Tau::kHeight), size_t(Tau::kWidth)};
    if (ta.dtype != NpyDtype::kFloat32 || ta.shape != tau_shape)
      throw Error(tpath + ": wrong shape (expected float32 of shape (" + std::to_string(count) + ", 4, 64, 128), one image a scene)");
    const std::vector<float> tv = ta.values<float>();
    for (size_t i = 0; i < tv.size(); ++i)
      if (!std::isfinite(tv[i])) throw Error(tpath + ": a non-finite value (scene " + std::to_string(i / Tau::kSize) + ")");

    const NpzFile z = read_npz(base + ".solutions.npz");
    const std::vector<std::int32_t> inst = npz_values<std::int32_t>(z, "instance", {kNpyAnyExtent});
    std::vector<std::size_t> xshape;
    const std::vector<double> xv = npz_values<double>(z, "x", {std::int64_t(inst.size()), kNpyAnyExtent}, &xshape);
    const int dim = int(xshape[1]);
    if (!inst.empty()) {
      if (task_dim >= 0 && dim != task_dim)
        throw Error(z.path + ": x has " + std::to_string(dim) + " values a solution, the " + info.task + " problem " +
                    std::to_string(task_dim) + " variables");
      if (out.x_dim && dim != out.x_dim)
        throw Error(z.path + ": x has " + std::to_string(dim) + " values a solution, the shards before " + std::to_string(out.x_dim));
      out.x_dim = dim;
    }
    for (size_t i = 0; i < xv.size(); ++i)
      if (!std::isfinite(xv[i])) throw Error(z.path + ": x[" + std::to_string(i / size_t(dim)) + "] has a non-finite value");
    for (std::int32_t i : inst)
      if (i < first || i >= first + count)
        throw Error(z.path + ": instance index " + std::to_string(i) + " is outside the shard (instances " + std::to_string(first) +
                    " .. " + std::to_string(first + count - 1) + ")");

    for (Scene& sc : scenes) out.scenes.push_back(std::move(sc));
    out.tau.insert(out.tau.end(), tv.begin(), tv.end());
    out.x.insert(out.x.end(), xv.begin(), xv.end());
    for (std::int32_t i : inst) out.instance.push_back(int(row0 + (i - first)));
  }
  return out;
}

SplitData split_instances(SplitData& data, std::int64_t first, std::int64_t count) {
  const std::int64_t n = data.instances();
  if (first < 0 || count < 0 || first > n || count > n - first)
    throw Error("split_instances: instances [" + std::to_string(first) + ", " + std::to_string(first + count) + ") are not inside the " +
                std::to_string(n) + " instances");
  DGCS_CHECK(data.tau.size() == size_t(n) * Tau::kSize, "split_instances: tau does not hold one image per scene");
  DGCS_CHECK(data.x.size() == data.instance.size() * size_t(data.x_dim), "split_instances: x does not hold rows x x_dim values");
  const std::int64_t end = first + count;
  const size_t d = size_t(data.x_dim);
  SplitData out;
  out.task = data.task;
  out.x_dim = data.x_dim;
  out.scenes.assign(std::make_move_iterator(data.scenes.begin() + first), std::make_move_iterator(data.scenes.begin() + end));
  data.scenes.erase(data.scenes.begin() + first, data.scenes.begin() + end);
  const auto t0 = data.tau.begin() + std::ptrdiff_t(size_t(first) * Tau::kSize), t1 = data.tau.begin() + std::ptrdiff_t(size_t(end) * Tau::kSize);
  out.tau.assign(t0, t1);
  data.tau.erase(t0, t1);
  std::vector<double> keep_x;
  std::vector<int> keep_instance;
  keep_x.reserve(data.x.size());
  keep_instance.reserve(data.instance.size());
  for (size_t r = 0; r < data.instance.size(); ++r) {
    const int i = data.instance[r];
    const auto row = data.x.begin() + std::ptrdiff_t(r * d);
    if (i >= first && i < end) {
      out.instance.push_back(int(i - first));
      out.x.insert(out.x.end(), row, row + std::ptrdiff_t(d));
    } else {
      keep_instance.push_back(i >= end ? int(i - count) : i);
      keep_x.insert(keep_x.end(), row, row + std::ptrdiff_t(d));
    }
  }
  data.x = std::move(keep_x);
  data.instance = std::move(keep_instance);
  return out;
}

std::int64_t to_canonical_object_frames(SplitData& data) {
  if (!canonical_object_frames_built(data.task))
    throw Error("canonical object frames are built for pick-place only, not for the dataset's task '" + data.task + "'");
  std::vector<ObjectTurns> turns;
  turns.reserve(data.scenes.size());
  std::int64_t turned = 0;
  for (Scene& s : data.scenes) {
    turns.push_back(to_canonical_object_frames(s));
    turned += turns.back().any();
  }
  for (std::int64_t r = 0; r < data.rows(); ++r)
    solution_to_turned_frames(data.task, turns[std::size_t(data.instance[std::size_t(r)])], data.x.data() + r * data.x_dim, data.x_dim);
  return turned;
}

}  // namespace dgcs
