// Reading a finished dataset back (docs/dataset-format.md): one split's scenes and solutions,
// every shard checked against its record first. For benchmarks and evaluations that need the
// solutions as plain rows (the training loader in apps/dgcs/cmd_train.cpp reads tau too).
#pragma once

#include <string>
#include <vector>

#include "dgcs/dataset/dataset.h"
#include "dgcs/scene.h"

namespace dgcs {

struct DatasetSplitRows {
  std::string task;
  DatasetSpec spec;
  std::vector<Scene> scenes;                  // instance order
  int dim = 0;                                // values per solution
  std::vector<std::vector<double>> x;         // every solution of the split
  std::vector<int> instance;                  // its instance (index into scenes)
  std::vector<int> mode;                      // its mode code
};

// The path prefix of one shard's files: DIR/split/shard-00003 (add ".scenes.json", ...).
std::string dataset_shard_base(const std::string& dir, const std::string& split, int shard);

// The scenes of one shard (base + ".scenes.json"), which must hold `count`. Throws dgcs::Error
// naming the file when it is not JSON, holds another count, or a scene is invalid.
std::vector<Scene> read_shard_scenes(const std::string& base, long long count);

// Throws dgcs::Error naming the folder, shard or file when the dataset is missing, incomplete,
// damaged (a checksum) or malformed.
DatasetSplitRows read_dataset_split(const std::string& dir, const std::string& split);

}  // namespace dgcs
