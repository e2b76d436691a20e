// `dgcs dataset pool DIR --out P.npz [--rows K]`: the train split's solutions thinned to K evenly
// spread rows (thin_rows), readable as a Rand Data pool (load_solutions); bad input refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "cli_runner.h"
#include "dgcs/dataset/dataset_reader.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/solutions_file.h"
#include "dgcs/projection/seeders.h"

namespace {

namespace fs = std::filesystem;
using dgcs::test::CliRun;
using dgcs::test::run_cli;

TEST(SeedersThinRows, EvenlySpreadOrAll) {
  std::vector<std::vector<double>> rows;
  for (int i = 0; i < 10; ++i) rows.push_back({double(i)});
  EXPECT_EQ(dgcs::thin_rows(rows, 4), (std::vector<std::vector<double>>{{0}, {2}, {5}, {7}}));
  EXPECT_EQ(dgcs::thin_rows(rows, 10), rows);
  EXPECT_EQ(dgcs::thin_rows(rows, 50), rows);
  EXPECT_TRUE(dgcs::thin_rows(rows, 0).empty());
}

TEST(DatasetPool, ThinsTheTrainSplitIntoARandDataPool) {
  const fs::path dir = fs::temp_directory_path() / ("dgcs_pool_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string data = (dir / "data").string(), out = (dir / "pool.npz").string();
  CliRun r = run_cli("dataset generate --task pick-place --difficulty easy --out '" + data +
                     "' --problems 3 --solutions 2 --test-problems 1 --test-solutions 1 --workers 1 --progress log");
  ASSERT_EQ(r.status, 0) << r.out;
  const dgcs::DatasetSplitRows train = dgcs::read_dataset_split(data, "train");
  ASSERT_GE(train.x.size(), 3u);
  r = run_cli("dataset pool '" + data + "' --rows 3 --out '" + out + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(dgcs::load_solutions(out, 28), dgcs::thin_rows(train.x, 3));
  const dgcs::NpzFile z = dgcs::read_npz(out);
  ASSERT_NE(z.find("task"), nullptr);
  EXPECT_EQ(dgcs::decode_npy(*z.find("task")).bytes, "pick-place");
  r = run_cli("dataset pool '" + data + "' --rows 0 --out '" + (dir / "x.npz").string() + "'");
  EXPECT_EQ(r.status, 2) << r.out;
  r = run_cli("dataset pool '" + (dir / "missing").string() + "' --out '" + (dir / "x.npz").string() + "'");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_FALSE(fs::exists(dir / "x.npz"));
  fs::remove_all(dir);
}

}  // namespace
