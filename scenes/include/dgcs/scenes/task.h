// One task (pick-place, assembly, handover) behind one interface: everything the data flow
// scene -> tau + constraint graph -> seeds -> projection -> samples needs to know of it.
// Commands, datasets and benchmarks take a task by name through task_spec(); a task is added by
// writing one TaskSpec and listing it in tasks.cpp.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dgcs/math/philox.h"
#include "dgcs/problem/problem.h"
#include "dgcs/scene.h"

namespace dgcs {

class ScenePicture;
struct Rgb;

// The instance distributions of every task (docs/scene-format.md, "Difficulty presets"):
// kEasy is the distribution of format version 1 (unchanged, bit for bit); kHard, the default, is
// calibrated to the paper's Fig. 6 (Rand Data needs ~3-4.5 trials) and every kHard instance is
// checked solvable by the task's dataset sequence (else redrawn). A scene file records its
// preset ("difficulty": "easy" | "hard", or "none" for hand-made and version-1 files).
enum class Difficulty { kEasy, kHard };
constexpr Difficulty kDefaultDifficulty = Difficulty::kHard;
std::string difficulty_name(Difficulty d);                 // "easy", "hard"
Difficulty parse_difficulty(const std::string& name);     // throws dgcs::Error listing the presets
const std::vector<std::string>& difficulty_names();        // {"easy", "hard"}

// How a kHard instance was found (sample_scene's optional report).
struct SampleReport {
  int redraws = 0;          // geometric draws refused because the dataset sequence found no solution
  long long attempts = 0;   // projections the solvability checks made, over every draw
};

class TaskSpec {
 public:
  virtual ~TaskSpec() = default;

  virtual std::string name() const = 0;     // "pick-place", "assembly", "handover"
  virtual std::string summary() const = 0;  // one line for help texts

  // A random instance of a preset, a function of (seed, difficulty) only. kEasy: the same scene
  // on every machine. kHard: draw k = 0, 1, ... of the preset's geometry until the task's dataset
  // sequence (modes(), mode_seed(), the projection: kSolvableAttempts seeds, round robin over the
  // modes) finds a feasible solution; so a kHard scene also depends on the constraint rows and on
  // Ipopt's arithmetic, and is solvable by construction. report (optional) says how many draws
  // were refused. Throws dgcs::Error after kMaxRedraws refused draws.
  Scene sample_scene(std::uint64_t seed, Difficulty difficulty, SampleReport* report = nullptr) const;
  Scene sample_scene(std::uint64_t seed) const { return sample_scene(seed, kDefaultDifficulty); }
  static constexpr int kSolvableAttempts = 24;  // seeds of one solvability check
  static constexpr int kSolvableMaxIter = 300;  // Ipopt max_iter of the check (the datasets')
  static constexpr int kMaxRedraws = 200;
  // Whether the dataset sequence finds a feasible solution of `scene` within `attempts` seeds
  // (in this process, one solve after the other); *used: the projections made.
  bool dataset_sequence_solves(const Scene& scene, int attempts, long long* used = nullptr) const;

  // Draw number `draw` (0, 1, ...) of the preset's geometry, unchecked: for kEasy only draw 0
  // exists (the version-1 distribution); for kHard every draw is a function of (seed, draw).
  virtual Scene draw_scene(std::uint64_t seed, Difficulty difficulty, int draw) const = 0;

  // The constraint problem of a scene of this task. Throws dgcs::Error naming what is wrong
  // with the scene (wrong task, missing robot or object, too many obstacles, ...).
  virtual std::unique_ptr<Problem> make_problem(const Scene& scene) const = 0;

  // The Rand seeder's reference point (section 6.4: "randomized initial guess around a
  // reference value"): num_variables() values, quaternions unit, inside the bounds.
  virtual std::vector<double> reference_point(const Problem& problem) const = 0;

  // The diversity-ensuring sampling sequence of the datasets (section 6.2): discrete modes,
  // coded as integers in [0, num_mode_codes()), and a seed drawn inside a mode.
  virtual int num_mode_codes() const = 0;
  // e.g. "grasp=y approach=-z upright"; "unknown(c)" for a code outside [0, num_mode_codes())
  // (a damaged dataset's), never a throw.
  std::string mode_label(int code) const {
    if (code < 0 || code >= num_mode_codes()) return "unknown(" + std::to_string(code) + ")";
    return label_of_mode(code);
  }
  // The modes this problem admits, in the order the dataset's round-robin visits them.
  virtual std::vector<int> modes(const Problem& problem) const = 0;
  // A seed inside mode `code`, drawn from rng only (deterministic).
  virtual std::vector<double> mode_seed(const Problem& problem, int code, PhiloxStream& rng) const = 0;
  // The mode a variable assignment x is in.
  virtual int classify_mode(const Problem& problem, const double* x) const = 0;

  // mode_label of a code in [0, num_mode_codes()).
  virtual std::string label_of_mode(int code) const = 0;

  // Draws a solution x over the scene's top view (the robots' spheres at each keyframe, the
  // objects where x puts them), in `color`.
  virtual void draw_solution(ScenePicture& picture, const Problem& problem, const double* x, Rgb color) const = 0;
  // One line under the picture's legend saying how draw_solution draws (which keyframe is faint).
  virtual std::string solution_legend() const { return "the robots' spheres at each keyframe"; }
};

// The task of that name; throws dgcs::Error listing the known tasks otherwise.
const TaskSpec& task_spec(const std::string& name);

}  // namespace dgcs
