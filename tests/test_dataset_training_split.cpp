// read_dataset_info / read_split / split_instances (training_split.h): small generated datasets of
// pick-place and of handover read back (the rows, tau and scenes the shards hold, every row
// feasible for its scene); refusals name the problem (not a dataset, a corrupted shard, wrong
// shapes, an instance outside its shard); split_instances re-indexes both sides.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_runner.h"
#include "dgcs/dataset/dataset_reader.h"
#include "dgcs/dataset/sha256.h"
#include "dgcs/dataset/training_split.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tau.h"

namespace {

namespace fs = std::filesystem;
using dgcs::DatasetInfo;
using dgcs::SplitData;

class TrainingSplit : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("dgcs_training_split_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    auto r = dgcs::test::run_cli("dataset generate --task pick-place --problems 3 --solutions 2 --shard-size 2 "
                                 "--test-problems 1 --test-solutions 1 --workers 2 --quiet --out '" + pp() + "'");
    ASSERT_EQ(r.status, 0) << r.out;
    r = dgcs::test::run_cli("dataset generate --task handover --problems 2 --solutions 1 --shard-size 2 --test-problems 0 "
                            "--workers 2 --quiet --out '" + ho() + "'");
    ASSERT_EQ(r.status, 0) << r.out;
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static std::string pp() { return (root_ / "pp").string(); }
  static std::string ho() { return (root_ / "ho").string(); }
  static std::string path(const std::string& name) { return (root_ / name).string(); }
  // A copy of the pick-place dataset to damage.
  static std::string copy(const std::string& name) {
    const std::string d = path(name);
    fs::remove_all(d);
    fs::copy(pp(), d, fs::copy_options::recursive);
    return d;
  }
  static fs::path root_;
};
fs::path TrainingSplit::root_;

// The message of the dgcs::Error that f throws ("" and a failure when it throws none).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const dgcs::Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no dgcs::Error";
  return "";
}
#define EXPECT_MESSAGE(msg, text) EXPECT_NE((msg).find(text), std::string::npos) << "expected '" << (text) << "' in: " << (msg)

// Rewrites a shard's record so that its checksums match the files as they are now (a
// consistently made but wrong shard, which only the content checks can catch).
void resign(const std::string& dir, const std::string& split, int shard) {
  const std::string base = dgcs::dataset_shard_base(dir, split, shard);
  auto rec = nlohmann::json::parse(dgcs::read_file(base + ".record.json"));
  for (auto& [file, fe] : rec.at("files").items()) {
    std::uint64_t bytes = 0;
    fe["sha256"] = dgcs::sha256_file(base + "." + file, &bytes);
    fe["bytes"] = bytes;
  }
  dgcs::write_file_atomic(base + ".record.json", rec.dump(1));
}

// A shard's solutions.npz rewritten with entry `name` replaced.
void replace_entry(const std::string& npz, const std::string& name, dgcs::NpyDtype dtype, const std::vector<std::size_t>& shape,
                   const void* data) {
  const dgcs::NpzFile z = dgcs::read_npz(npz);
  std::vector<dgcs::NpyArray> arrays;
  for (const std::string& n : z.names) arrays.push_back(dgcs::npz_require(z, n));
  std::vector<dgcs::NpzEntry> entries;
  for (size_t i = 0; i < z.names.size(); ++i) {
    if (z.names[i] == name)
      entries.push_back({name, dtype, shape, data});
    else
      entries.push_back({z.names[i], arrays[i].dtype, arrays[i].shape, arrays[i].bytes.data()});
  }
  dgcs::save_npz(npz, entries);
}

TEST_F(TrainingSplit, ReadsPickPlaceBackAsTheShardsHoldIt) {
  const DatasetInfo info = dgcs::read_dataset_info(pp());
  EXPECT_EQ(info.task, "pick-place");
  EXPECT_TRUE(info.complete);
  EXPECT_EQ(info.shards_of("train").size(), 2u);
  EXPECT_EQ(info.shards_of("test").size(), 1u);
  const SplitData train = dgcs::read_split(info, "train");
  EXPECT_EQ(train.task, "pick-place");
  ASSERT_EQ(train.instances(), 3);
  EXPECT_EQ(train.x_dim, 28);
  ASSERT_EQ(train.tau.size(), size_t(3) * dgcs::Tau::kSize);
  ASSERT_EQ(train.x.size(), size_t(train.rows()) * 28);
  EXPECT_GE(train.rows(), 3);
  // the same rows, in the same order, as the finished-dataset reader gives
  const auto rows = dgcs::read_dataset_split(pp(), "train");
  ASSERT_EQ(std::int64_t(rows.x.size()), train.rows());
  for (size_t r = 0; r < rows.x.size(); ++r) {
    EXPECT_EQ(train.instance[r], rows.instance[r]) << r;
    EXPECT_EQ(std::vector<double>(train.x.begin() + std::ptrdiff_t(r * 28), train.x.begin() + std::ptrdiff_t((r + 1) * 28)), rows.x[r])
        << r;
  }
  // tau: the two shards' images one after the other
  std::vector<float> tau = dgcs::load_npy(dgcs::dataset_shard_base(pp(), "train", 0) + ".tau.npy").values<float>();
  const auto t1 = dgcs::load_npy(dgcs::dataset_shard_base(pp(), "train", 1) + ".tau.npy").values<float>();
  tau.insert(tau.end(), t1.begin(), t1.end());
  EXPECT_EQ(train.tau, tau);
  // each scene's tau is the one rendered from it
  EXPECT_EQ(dgcs::render_tau(train.scenes[2]).data,
            std::vector<float>(train.tau.begin() + 2 * std::ptrdiff_t(dgcs::Tau::kSize), train.tau.end()));
  const SplitData test = dgcs::read_split(info, "test");
  EXPECT_EQ(test.instances(), 1);
  EXPECT_EQ(test.rows(), 1);
  EXPECT_MESSAGE(error_of([&] { dgcs::read_split(info, "validation"); }), "split must be train or test");
}

TEST_F(TrainingSplit, ReadsHandoverEveryRowFeasibleForItsScene) {
  const DatasetInfo info = dgcs::read_dataset_info(ho());
  EXPECT_EQ(info.task, "handover");
  const SplitData train = dgcs::read_split(info, "train");
  EXPECT_EQ(train.task, "handover");
  ASSERT_EQ(train.instances(), 2);
  EXPECT_EQ(train.x_dim, 62);
  ASSERT_GE(train.rows(), 1);
  const dgcs::TaskSpec& task = dgcs::task_spec("handover");
  for (std::int64_t r = 0; r < train.rows(); ++r) {
    ASSERT_GE(train.instance[size_t(r)], 0);
    ASSERT_LT(train.instance[size_t(r)], 2);
    const auto P = task.make_problem(train.scenes[size_t(train.instance[size_t(r)])]);
    EXPECT_LE(dgcs::check_violation(*P, train.x.data() + r * 62).max_violation(), 1e-6) << "row " << r;
  }
  // no test split: an empty SplitData that still says its task
  const SplitData test = dgcs::read_split(info, "test");
  EXPECT_EQ(test.task, "handover");
  EXPECT_EQ(test.instances(), 0);
  EXPECT_EQ(test.rows(), 0);
  EXPECT_TRUE(test.tau.empty());
}

TEST_F(TrainingSplit, SplitInstancesMovesInstancesWithTheirRowsAndReindexes) {
  const SplitData all = dgcs::read_split(dgcs::read_dataset_info(pp()), "train");
  SplitData rest = all;
  const SplitData held = dgcs::split_instances(rest, 1, 1);
  const size_t K = dgcs::Tau::kSize;
  const auto row = [](const SplitData& s, size_t r) {
    return std::vector<double>(s.x.begin() + std::ptrdiff_t(r * 28), s.x.begin() + std::ptrdiff_t((r + 1) * 28));
  };
  EXPECT_EQ(held.task, "pick-place");
  EXPECT_EQ(held.x_dim, 28);
  ASSERT_EQ(held.instances(), 1);
  ASSERT_EQ(rest.instances(), 2);
  EXPECT_EQ(held.tau, std::vector<float>(all.tau.begin() + std::ptrdiff_t(K), all.tau.begin() + std::ptrdiff_t(2 * K)));
  std::vector<float> rest_tau(all.tau.begin(), all.tau.begin() + std::ptrdiff_t(K));
  rest_tau.insert(rest_tau.end(), all.tau.begin() + std::ptrdiff_t(2 * K), all.tau.end());
  EXPECT_EQ(rest.tau, rest_tau);
  EXPECT_EQ(held.scenes[0].seed, all.scenes[1].seed);
  EXPECT_EQ(rest.scenes[0].seed, all.scenes[0].seed);
  EXPECT_EQ(rest.scenes[1].seed, all.scenes[2].seed);
  // every row went to one side, in order, its instance re-based
  size_t h = 0, k = 0;
  for (size_t r = 0; r < all.instance.size(); ++r) {
    const int i = all.instance[r];
    if (i == 1) {
      ASSERT_LT(h, held.instance.size());
      EXPECT_EQ(held.instance[h], 0);
      EXPECT_EQ(row(held, h), row(all, r));
      ++h;
    } else {
      ASSERT_LT(k, rest.instance.size());
      EXPECT_EQ(rest.instance[k], i == 0 ? 0 : 1);
      EXPECT_EQ(row(rest, k), row(all, r));
      ++k;
    }
  }
  EXPECT_EQ(h, held.instance.size());
  EXPECT_EQ(k, rest.instance.size());
  EXPECT_GT(h, 0u);
  EXPECT_EQ(rest.x.size(), rest.instance.size() * 28);
  // the last instances, as a held-out set; out-of-range requests refused
  SplitData rest2 = all;
  const SplitData last = dgcs::split_instances(rest2, 2, 1);
  EXPECT_EQ(last.scenes[0].seed, all.scenes[2].seed);
  EXPECT_EQ(rest2.instances(), 2);
  SplitData none = all;
  EXPECT_EQ(dgcs::split_instances(none, 3, 0).instances(), 0);
  EXPECT_EQ(none.rows(), all.rows());
  SplitData bad = all;
  EXPECT_MESSAGE(error_of([&] { dgcs::split_instances(bad, 2, 2); }), "are not inside the 3 instances");
  EXPECT_MESSAGE(error_of([&] { dgcs::split_instances(bad, -1, 1); }), "are not inside");
  EXPECT_EQ(bad.instances(), 3);
}

TEST_F(TrainingSplit, RefusesWhatIsNotADataset) {
  EXPECT_MESSAGE(error_of([&] { dgcs::read_dataset_info(path("no-such")); }), "no such folder");
  dgcs::write_file_atomic(path("file.txt"), "x");
  EXPECT_MESSAGE(error_of([&] { dgcs::read_dataset_info(path("file.txt")); }), "not a folder");
  fs::create_directories(path("empty"));
  EXPECT_MESSAGE(error_of([&] { dgcs::read_dataset_info(path("empty")); }), "no manifest.json");
  const std::string m = path("empty/manifest.json");
  dgcs::write_file_atomic(m, "{\"format\": \"dgcs-dataset\", \"shards\": [");
  std::string e = error_of([&] { dgcs::read_dataset_info(path("empty")); });
  EXPECT_MESSAGE(e, m);
  EXPECT_MESSAGE(e, "not JSON");
  dgcs::write_file_atomic(m, "{\"format\": \"something-else\"}");
  EXPECT_MESSAGE(error_of([&] { dgcs::read_dataset_info(path("empty")); }), "not a dgcs dataset manifest");
  dgcs::write_file_atomic(m, "{\"format\": \"dgcs-dataset\", \"shards\": [{\"split\": 3}]}");
  EXPECT_MESSAGE(error_of([&] { dgcs::read_dataset_info(path("empty")); }), "malformed manifest");
  dgcs::write_file_atomic(m, "{\"format\": \"dgcs-dataset\", \"spec\": {\"task\": \"mobile\"}, \"shards\": []}");
  e = error_of([&] { dgcs::read_dataset_info(path("empty")); });
  EXPECT_MESSAGE(e, "a dataset of task 'mobile'");
  EXPECT_MESSAGE(e, "known tasks");
  // a shard the spec does not have
  const std::string d = copy("extra");
  auto j = nlohmann::json::parse(dgcs::read_file(d + "/manifest.json"));
  auto extra = j.at("shards").at(0);
  extra["shard"] = 7;
  j.at("shards").push_back(extra);
  dgcs::write_file_atomic(d + "/manifest.json", j.dump(1));
  EXPECT_MESSAGE(error_of([&] { dgcs::read_dataset_info(d); }), "lists train shard 7, which its spec does not have");
}

TEST_F(TrainingSplit, RefusesACorruptedShard) {
  const std::string d = copy("corrupt");
  const std::string tau = dgcs::dataset_shard_base(d, "train", 1) + ".tau.npy";
  std::string bytes = dgcs::read_file(tau);
  bytes[bytes.size() / 2] ^= 0x40;
  dgcs::write_file_atomic(tau, bytes);
  const DatasetInfo info = dgcs::read_dataset_info(d);
  const std::string e = error_of([&] { dgcs::read_split(info, "train"); });
  EXPECT_MESSAGE(e, "train shard 1 fails its checksums");
  EXPECT_MESSAGE(e, tau);
  EXPECT_EQ(dgcs::read_split(info, "test").instances(), 1) << "the other split is intact";
}

TEST_F(TrainingSplit, RefusesWrongShapesAndInstancesOutsideTheShard) {
  const std::string base_of_pp = dgcs::dataset_shard_base(pp(), "train", 0);
  const auto inst = dgcs::npz_values<std::int32_t>(dgcs::read_npz(base_of_pp + ".solutions.npz"), "instance", {dgcs::kNpyAnyExtent});
  const size_t rows = inst.size();
  ASSERT_GE(rows, 1u);
  {  // x of 27 values a row
    const std::string d = copy("narrow");
    const std::string npz = dgcs::dataset_shard_base(d, "train", 0) + ".solutions.npz";
    const std::vector<double> x(rows * 27, 0.5);
    replace_entry(npz, "x", dgcs::NpyDtype::kFloat64, {rows, 27}, x.data());
    resign(d, "train", 0);
    const std::string e = error_of([&] { dgcs::read_split(dgcs::read_dataset_info(d), "train"); });
    EXPECT_MESSAGE(e, npz);
    EXPECT_MESSAGE(e, "x has 27 values a solution, the pick-place problem 28 variables");
  }
  {  // x as float32
    const std::string d = copy("float-x");
    const std::string npz = dgcs::dataset_shard_base(d, "train", 0) + ".solutions.npz";
    const std::vector<float> x(rows * 28, 0.5f);
    replace_entry(npz, "x", dgcs::NpyDtype::kFloat32, {rows, 28}, x.data());
    resign(d, "train", 0);
    const std::string e = error_of([&] { dgcs::read_split(dgcs::read_dataset_info(d), "train"); });
    EXPECT_MESSAGE(e, npz + ": entry 'x' must be float64 of shape (" + std::to_string(rows) + ", *), holds float32");
  }
  {  // one row fewer in x than in instance
    const std::string d = copy("short-x");
    const std::string npz = dgcs::dataset_shard_base(d, "train", 0) + ".solutions.npz";
    const std::vector<double> x((rows - 1) * 28, 0.5);
    replace_entry(npz, "x", dgcs::NpyDtype::kFloat64, {rows - 1, 28}, x.data());
    resign(d, "train", 0);
    EXPECT_MESSAGE(error_of([&] { dgcs::read_split(dgcs::read_dataset_info(d), "train"); }), "entry 'x' must be float64 of shape");
  }
  {  // tau of the wrong size
    const std::string d = copy("small-tau");
    const std::string tau = dgcs::dataset_shard_base(d, "train", 0) + ".tau.npy";
    const std::vector<float> t(2 * 4 * 64 * 64, 0.f);
    dgcs::save_npy(tau, {2, 4, 64, 64}, t.data());
    resign(d, "train", 0);
    const std::string e = error_of([&] { dgcs::read_split(dgcs::read_dataset_info(d), "train"); });
    EXPECT_MESSAGE(e, tau + ": wrong shape (expected float32 of shape (2, 4, 64, 128)");
  }
  {  // an instance index outside the shard
    const std::string d = copy("outside");
    const std::string npz = dgcs::dataset_shard_base(d, "train", 0) + ".solutions.npz";
    std::vector<std::int32_t> bad = inst;
    bad.back() = 99;
    replace_entry(npz, "instance", dgcs::NpyDtype::kInt32, {rows}, bad.data());
    resign(d, "train", 0);
    const std::string e = error_of([&] { dgcs::read_split(dgcs::read_dataset_info(d), "train"); });
    EXPECT_MESSAGE(e, npz + ": instance index 99 is outside the shard (instances 0 .. 1)");
  }
  {  // a missing entry
    const std::string d = copy("no-instance");
    const std::string npz = dgcs::dataset_shard_base(d, "train", 0) + ".solutions.npz";
    const dgcs::NpzFile z = dgcs::read_npz(npz);
    const dgcs::NpyArray x = dgcs::npz_require(z, "x");
    dgcs::save_npz(npz, {{"x", x.dtype, x.shape, x.bytes.data()}});
    resign(d, "train", 0);
    EXPECT_MESSAGE(error_of([&] { dgcs::read_split(dgcs::read_dataset_info(d), "train"); }), npz + ": no entry 'instance'");
  }
}

}  // namespace
