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

class TaskSpec {
 public:
  virtual ~TaskSpec() = default;

  virtual std::string name() const = 0;     // "pick-place", "assembly", "handover"
  virtual std::string summary() const = 0;  // one line for help texts

  // A random instance, a function of `seed` only (the same scene on every machine).
  virtual Scene sample_scene(std::uint64_t seed) const = 0;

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
