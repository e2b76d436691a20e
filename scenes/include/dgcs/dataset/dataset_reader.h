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

// Throws dgcs::Error naming the folder, shard or file when the dataset is missing, incomplete,
// damaged (a checksum) or malformed.
DatasetSplitRows read_dataset_split(const std::string& dir, const std::string& split);

}  // namespace dgcs
