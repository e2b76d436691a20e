// `dgcs scene new --task T --seed S --out F.json`: sample a random instance of a task and save it.
// `dgcs scene validate F.json`: load a scene file (every field is checked) and report.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli.h"
#include "dgcs/error.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tasks.h"

namespace {

using dgcs::cli::Args;
using dgcs::cli::UsageError;

std::string known_tasks_list() {
  std::string s;
  for (const std::string& t : dgcs::known_tasks()) s += (s.empty() ? "" : ", ") + t;
  return s;
}

// A seed: decimal digits only, 0 .. 2^64 - 1.
std::uint64_t parse_seed(const std::string& text) {
  const UsageError bad{"--seed: '" + text + "' is not a non-negative integer (0 .. 18446744073709551615)"};
  if (text.empty() || text.size() > 20) throw bad;
  std::uint64_t v = 0;
  for (const char c : text) {
    if (c < '0' || c > '9') throw bad;
    const std::uint64_t d = std::uint64_t(c - '0');
    if (v > (UINT64_MAX - d) / 10) throw bad;
    v = v * 10 + d;
  }
  return v;
}

std::string fmt(double v, const char* f = "%.3f") {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string plural(std::size_t n, const char* word) {
  return std::to_string(n) + " " + word + (n == 1 ? "" : "s");
}

int scene_new(const std::vector<std::string>& args) {
  const Args a(args, {"task", "seed", "out", "difficulty"});
  a.expect_positional(0, "no positional arguments");
  const std::string task = a.require("task");
  const std::uint64_t seed = parse_seed(a.require("seed"));
  const std::string out = a.require("out");
  const auto& tasks = dgcs::known_tasks();
  if (std::find(tasks.begin(), tasks.end(), task) == tasks.end())
    throw UsageError{"--task: unknown task '" + task + "' (known: " + known_tasks_list() + ")"};
  dgcs::Difficulty difficulty = dgcs::kDefaultDifficulty;
  if (auto d = a.get("difficulty")) {
    try {
      difficulty = dgcs::parse_difficulty(*d);
    } catch (const dgcs::Error& e) {
      throw UsageError{std::string("--difficulty: ") + e.what()};
    }
  }
  dgcs::SampleReport report;
  const dgcs::Scene scene = dgcs::task_spec(task).sample_scene(seed, difficulty, &report);
  dgcs::save_scene(out, scene);
  std::cout << "wrote " << out << ": " << task << " seed " << seed << " (" << dgcs::difficulty_name(difficulty);
  if (difficulty != dgcs::Difficulty::kEasy)
    std::cout << ", solvable: the dataset sequence solved it, " << plural(std::size_t(report.redraws), "draw")
              << " redrawn, " << report.attempts << (report.attempts == 1 ? " projection" : " projections");
  std::cout << "), " << plural(scene.robots.size(), "robot")
            << (scene.robots.size() && scene.robots[0].mobile ? " (mobile)" : "") << ", "
            << plural(scene.obstacles.size(), "obstacle");
  for (const dgcs::Box& o : scene.objects)
    std::cout << ", " << o.name << " " << fmt(o.size.x) << " x " << fmt(o.size.y) << " x " << fmt(o.size.z) << " m at ("
              << fmt(o.pose.position.x) << ", " << fmt(o.pose.position.y) << ")";
  for (const dgcs::GoalRegion& g : scene.goals)
    std::cout << ", goal " << fmt(g.size[0]) << " x " << fmt(g.size[1]) << " m at (" << fmt(g.pose.position.x) << ", "
              << fmt(g.pose.position.y) << ")";
  std::cout << "\n";
  return 0;
}

int scene_validate(const std::vector<std::string>& args) {
  const Args a(args, {});
  a.expect_positional(1, "a scene file");
  const std::string path = a.positional()[0];
  const dgcs::Scene s = dgcs::load_scene(path);  // dgcs::Error: main prints it, exit 1
  // The file is valid; the task's model must also accept it (what solve, check, datasets need).
  std::unique_ptr<dgcs::Problem> problem;
  try {
    problem = dgcs::task_spec(s.task).make_problem(s);
  } catch (const dgcs::Error& e) {
    throw dgcs::Error(path + ": a valid scene file, but the " + s.task + " model refuses it: " + e.what());
  }
  std::cout << "OK " << path << ": " << s.task << ", version " << s.version << ", seed " << s.seed << ", difficulty " << s.difficulty << ": "
            << plural(s.robots.size(), "robot") << ", " << plural(s.obstacles.size(), "obstacle") << ", "
            << plural(s.objects.size(), "object") << ", " << plural(s.goals.size(), "goal") << "; problem "
            << problem->num_variables() << " variables, " << problem->num_constraints() << " constraints\n";
  return 0;
}

int run_scene(const std::vector<std::string>& args) {
  if (args.empty()) throw UsageError{"expected a subcommand: new or validate"};
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "new") return scene_new(rest);
  if (args[0] == "validate") return scene_validate(rest);
  throw UsageError{"unknown subcommand '" + args[0] + "' (expected new or validate)"};
}

const bool registered = dgcs::cli::register_command(
    {"scene", "sample a scene file (new) or check one (validate)",
     "dgcs scene new --task pick-place|assembly|handover --seed S --out F.json [--difficulty hard|easy]\n"
     "         (default hard: calibrated to the paper, checked solvable; easy: the version-1 distribution)\n"
     "       dgcs scene validate F.json",
     run_scene});

}  // namespace
