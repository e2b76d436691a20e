// A dataset's split as training reads it (docs/dataset-format.md), for any task: every scene, its
// image tau and its solutions, each committed shard verified against its checksums first.
// `dgcs train` loads its data through this; dataset_reader.h reads finished datasets as rows.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dgcs/dataset/dataset.h"
#include "dgcs/scene.h"

namespace dgcs {

// One committed shard, as the manifest lists it.
struct DatasetShardInfo {
  std::string split;                // "train" or "test"
  int shard = 0;                    // its number within the split
  std::int64_t first_instance = 0;  // instances [first_instance, first_instance + instances) of the split
  std::int64_t instances = 0;
};

// What a dataset folder's manifest says.
struct DatasetInfo {
  std::string dir;                        // the dataset folder
  std::string manifest_path;              // dir/manifest.json
  std::string task;                       // the dataset's task (spec.task), one task_spec() knows
  DatasetSpec spec;
  bool complete = false;                  // every shard committed (else training uses the committed ones)
  std::vector<DatasetShardInfo> shards;   // the committed shards, train then test, by number
  std::vector<DatasetShardInfo> shards_of(const std::string& split) const;
};

// Reads dir/manifest.json. Throws dgcs::Error naming the path and what is wrong when `dir` is no
// folder ("no such folder", "not a folder"), holds no manifest.json, the manifest is not JSON, not
// a dgcs dataset's, malformed ("a malformed manifest (...)"), of a task dgcs does not know, or lists
// a shard that the spec does not have.
DatasetInfo read_dataset_info(const std::string& dir);

// One split of a dataset, as training reads it.
struct SplitData {
  std::string task;              // the dataset's task (from its manifest spec)
  std::vector<Scene> scenes;     // [instances]
  std::vector<float> tau;        // instances x 4 x 64 x 128 (Tau's layout), finite
  std::vector<double> x;         // rows x x_dim, as stored (finite)
  std::vector<int> instance;     // [rows]: index into scenes
  int x_dim = 0;                 // values per solution (0 while there is no row)
  std::int64_t rows() const { return std::int64_t(instance.size()); }
  std::int64_t instances() const { return std::int64_t(scenes.size()); }
};

// Split "train" or "test" of the dataset: its committed shards in order. Each shard's files are
// verified against its checksums (verify_shard) first; then its scenes (all of the dataset's
// task), tau (float32 of shape (instances, 4, 64, 128), finite) and solutions (x float64 of shape
// (rows, x_dim), finite; instance int32 of shape (rows,), each inside the shard) are checked.
// x_dim comes from the stored x: the same in every shard and the task's number of variables.
// Throws dgcs::Error naming the shard or file and what is wrong ("train shard 3 fails its
// checksums: ..."). A split without a committed shard gives an empty SplitData (task set).
SplitData read_split(const DatasetInfo& info, const std::string& split);

// Moves instances [first, first + count) of `data`, with their scenes, tau and rows, out of it
// into the returned SplitData (instance indices re-based to 0 there; the rows left in `data`
// re-indexed to its remaining scenes; row order kept on both sides). For held-out sets. Throws
// dgcs::Error when the range is not inside [0, data.instances()).
SplitData split_instances(SplitData& data, std::int64_t first, std::int64_t count);

// The split in its objects' canonical frames (scenes/object_frames.h, docs/object-frames.md): each
// scene whose object is turned by pi there gets the turned pose, and its rows are re-expressed for
// it (exactly; tau is unchanged: the picture of the same box). Returns how many instances were
// turned. Throws dgcs::Error naming the task when it has no canonical frames built.
std::int64_t to_canonical_object_frames(SplitData& data);

}  // namespace dgcs
