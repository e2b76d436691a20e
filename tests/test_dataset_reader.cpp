// read_dataset_split (dataset_reader.h): a generated dataset read back (its rows are the ones the
// solutions.npz holds, each feasible for its scene), and a manifest whose shard list lost a
// record, or is malformed, refused with the manifest's path.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_runner.h"
#include "dgcs/dataset/dataset_reader.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/scenes/tasks.h"

namespace {

namespace fs = std::filesystem;

TEST(DatasetReader, ReadsBackAndRefusesAnIncompleteShardList) {
  const fs::path root = fs::temp_directory_path() / ("dgcs_reader_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const std::string dir = (root / "ds").string();
  const auto r = dgcs::test::run_cli("dataset generate --task pick-place --problems 3 --solutions 2 --shard-size 2 "
                                     "--test-problems 1 --test-solutions 1 --workers 2 --quiet --out '" + dir + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto train = dgcs::read_dataset_split(dir, "train");
  EXPECT_EQ(train.task, "pick-place");
  EXPECT_EQ(train.scenes.size(), 3u);
  EXPECT_EQ(train.dim, 28);
  ASSERT_EQ(train.x.size(), train.instance.size());
  ASSERT_GE(train.x.size(), 3u);
  for (size_t i = 0; i < train.x.size(); ++i) {
    const auto P = dgcs::make_problem(train.scenes[size_t(train.instance[i])]);
    EXPECT_LE(dgcs::check_violation(*P, train.x[i].data()).max_violation(), 1e-6) << "solution " << i;
  }
  EXPECT_EQ(dgcs::read_dataset_split(dir, "test").scenes.size(), 1u);
  EXPECT_THROW(dgcs::read_dataset_split(dir, "validation"), dgcs::Error);

  // a shard record removed from a manifest that still says complete
  const std::string m = dir + "/manifest.json";
  const std::string good = dgcs::read_file(m);
  auto j = nlohmann::json::parse(good);
  auto& shards = j.at("shards");
  for (size_t k = 0; k < shards.size(); ++k)
    if (shards[k].at("split") == "train" && shards[k].at("shard") == 1) {
      shards.erase(k);
      break;
    }
  dgcs::write_file_atomic(m, j.dump(1));
  try {
    dgcs::read_dataset_split(dir, "train");
    FAIL() << "no error";
  } catch (const dgcs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("manifest.json: its train shards hold 2 instances, the spec 3"),
              std::string::npos)
        << e.what();
  }
  j.erase("shards");
  dgcs::write_file_atomic(m, j.dump(1));
  try {
    dgcs::read_dataset_split(dir, "train");
    FAIL() << "no error";
  } catch (const dgcs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("manifest.json: a malformed shard list"), std::string::npos) << e.what();
  }
  fs::remove_all(root);
}

}  // namespace
