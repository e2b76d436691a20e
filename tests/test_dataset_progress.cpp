// `dgcs dataset generate`'s progress (docs/dataset-format.md, "Progress"), through the real
// program: the lines count projections, their counts agree with what the dataset holds at the
// end (solutions, projections made), the wanted total is the spec's, counts never go back, and
// with --progress-every 0 lines come from inside a shard (a shard of several instances reports
// before it is done).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

int shell(const std::string& cmd, std::string* out) {
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  std::string text;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) text.append(buf, n);
  const int st = ::pclose(p);
  *out = text;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

struct Line {
  bool shard_done;
  long long projections, to_go, solutions, wanted, instances, total;
};

std::vector<Line> parse(const std::string& log) {
  std::vector<Line> out;
  const std::regex re(
      R"(^(progress|shard \S+ done): projections (\d+) done, ~(\d+) to go; solutions (\d+)/(\d+); instances (\d+)/(\d+); )");
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    std::smatch m;
    if (!std::regex_search(line, m, re)) continue;
    out.push_back({m[1].str() != "progress", std::stoll(m[2]), std::stoll(m[3]), std::stoll(m[4]), std::stoll(m[5]),
                   std::stoll(m[6]), std::stoll(m[7])});
  }
  return out;
}

void check_run(int workers) {
  const fs::path dir = fs::path(DGCS_BINARY_DIR) / "test_dataset_progress" / (std::to_string(::getpid()) + "_" + std::to_string(workers));
  fs::remove_all(dir);
  fs::create_directories(dir.parent_path());
  // 2 train shards (3 + 1 instances x 2 solutions), 1 test shard (2 instances x 3 solutions): 14 wanted
  const std::string cmd = std::string("'") + DGCS_CLI + "' dataset generate --task pick-place --difficulty easy --problems 4 " +
                          "--solutions 2 --test-problems 2 --test-solutions 3 --shard-size 3 --seed 3 --workers " +
                          std::to_string(workers) + " --progress log --progress-every 0 --out '" + dir.string() + "'";
  std::string log;
  ASSERT_EQ(shell(cmd, &log), 0) << log;
  const std::vector<Line> lines = parse(log);
  ASSERT_GE(lines.size(), 3u) << log;
  long long shards_done = 0, inside = 0;
  for (size_t i = 0; i < lines.size(); ++i) {
    const Line& l = lines[i];
    EXPECT_EQ(l.wanted, 14) << log;
    EXPECT_EQ(l.total, 6) << log;
    EXPECT_LE(l.solutions, l.projections) << log;
    if (i > 0) {
      EXPECT_GE(l.projections, lines[i - 1].projections) << "went back, line " << i << "\n" << log;
      EXPECT_GE(l.solutions, lines[i - 1].solutions) << log;
      EXPECT_GE(l.instances, lines[i - 1].instances) << log;
    }
    shards_done += l.shard_done;
    // a line from inside the first shard: fewer than its 3 instances done
    inside += !l.shard_done && l.instances < 3 && l.projections > 0;
  }
  EXPECT_EQ(shards_done, 3) << log;
  EXPECT_GT(inside, 0) << "no progress line from inside a shard\n" << log;
  // the last line: everything done, and its counts are the dataset's
  const Line& last = lines.back();
  EXPECT_TRUE(last.shard_done);
  EXPECT_EQ(last.instances, 6);
  EXPECT_EQ(last.to_go, 0);
  const json manifest = json::parse(slurp(dir / "manifest.json"));
  EXPECT_EQ(last.solutions, manifest.at("solutions").get<long long>()) << log;
  long long projected = 0;
  for (const std::string split : {"train", "test"})
    for (const auto& e : fs::directory_iterator(dir / split)) {
      const std::string name = e.path().filename().string();
      if (name.size() <= 11 || name.substr(name.size() - 11) != ".stats.json") continue;
      const json stats = json::parse(slurp(e.path()));  // (not a temporary: the loop holds a reference)
      for (const auto& inst : stats.at("instances")) projected += inst.at("projected").get<long long>();
    }
  EXPECT_EQ(last.projections, projected) << log;
  fs::remove_all(dir);
}

TEST(DatasetProgress, LinesCountProjectionsInstanceParallel) { check_run(2); }
TEST(DatasetProgress, LinesCountProjectionsSerial) { check_run(0); }

TEST(DatasetProgress, RefusesBadOptions) {
  std::string out;
  const fs::path dir = fs::path(DGCS_BINARY_DIR) / "test_dataset_progress" / (std::to_string(::getpid()) + "_bad");
  fs::remove_all(dir);
  EXPECT_EQ(shell(std::string("'") + DGCS_CLI + "' dataset generate --difficulty paper --out '" + dir.string() + "'", &out), 2) << out;
  EXPECT_NE(out.find("--difficulty: unknown difficulty 'paper'"), std::string::npos) << out;
  EXPECT_EQ(shell(std::string("'") + DGCS_CLI + "' dataset generate --progress-every -1 --out '" + dir.string() + "'", &out), 2) << out;
  EXPECT_NE(out.find("--progress-every must be >= 0"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir)) << "nothing written on a usage error";
}

}  // namespace
