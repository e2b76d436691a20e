#include "dgcs/scenes/pick_place_task.h"

#include <cmath>

#include "dgcs/error.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/robot/panda.h"
#include "dgcs/scenes/pick_place_modes.h"
#include "dgcs/scenes/pick_place_sampler.h"
#include "dgcs/scenes/solution_picture.h"

namespace dgcs {

int pick_place_mode_code(int grasp_axis, int approach_axis, int approach_sign, bool flipped) {
  return ((grasp_axis * 3 + approach_axis) * 2 + (approach_sign > 0 ? 1 : 0)) * 2 + (flipped ? 1 : 0);
}

std::vector<double> pick_place_reference(const PickPlaceProblem& problem) {
  const auto& P = problem.params();
  std::vector<double> x(pick_place::kNumX, 0.0);
  // p: the goal centre, upright on the table, the goal frame's orientation
  x[0] = P.X_WG.p.x;
  x[1] = P.X_WG.p.y;
  x[2] = P.table_top_z + P.object_half.z;
  const Quatd qg = to_quat(P.X_WG.R);
  x[3] = qg.w; x[4] = qg.x; x[5] = qg.y; x[6] = qg.z;
  // t: a top grasp on the object's z axis, 15 mm below its top
  const double hz = P.object_half.z;
  x[7] = 0;
  x[8] = 0;
  x[9] = hz > 0.015 ? hz - 0.015 : 0.0;
  if (P.graspable[1] || !P.graspable[0]) {
    // TCP x = -O_x, y = O_y, z = -O_z: a half turn about y
    x[10] = 0; x[11] = 0; x[12] = 1; x[13] = 0;
  } else {
    // TCP x = O_y, y = O_x, z = -O_z: a half turn about (1, 1, 0) / sqrt 2
    const double s = std::sqrt(0.5);
    x[10] = 0; x[11] = s; x[12] = s; x[13] = 0;
  }
  for (int i = 0; i < panda::kArmDof; ++i) x[14 + i] = x[21 + i] = panda::kReady[i];
  return x;
}

std::vector<std::vector<double>> rand_seeds(const PickPlaceProblem& problem, std::uint64_t seed, int n,
                                            const RandSeederOptions& options) {
  return rand_seeds(problem, pick_place_reference(problem), seed, n, options);
}

namespace {

PickPlaceMode decode(int code) {
  PickPlaceMode m;
  m.flipped = code % 2;
  m.approach_sign = (code / 2) % 2 ? 1 : -1;
  m.approach_axis = (code / 4) % 3;
  m.grasp_axis = code / 12;
  return m;
}

int encode(const PickPlaceMode& m) { return pick_place_mode_code(m.grasp_axis, m.approach_axis, m.approach_sign, m.flipped); }

const PickPlaceProblem& as_pick_place(const Problem& problem) {
  const auto* pp = dynamic_cast<const PickPlaceProblem*>(&problem);
  if (!pp) throw Error("pick-place: the problem is a '" + problem.task() + "' problem");
  return *pp;
}

class PickPlaceTask final : public TaskSpec {
 public:
  std::string name() const override { return "pick-place"; }
  std::string summary() const override { return "one fixed Panda picks a box and places it in a goal region"; }
  using TaskSpec::sample_scene;
  Scene draw_scene(std::uint64_t seed, Difficulty difficulty, int draw) const override {
    if (difficulty == Difficulty::kEasy) {
      DGCS_CHECK(draw == 0, "pick_place: the easy preset has one draw per seed");
      return sample_pick_place_scene(seed);
    }
    return draw_hard_pick_place_scene(seed, draw);
  }
  std::unique_ptr<Problem> make_problem(const Scene& scene) const override {
    return std::make_unique<PickPlaceProblem>(scene);
  }
  std::vector<double> reference_point(const Problem& problem) const override {
    return pick_place_reference(as_pick_place(problem));
  }
  int num_mode_codes() const override { return 36; }
  std::string label_of_mode(int code) const override { return decode(code).label(); }
  std::vector<int> modes(const Problem& problem) const override {
    std::vector<int> codes;
    for (const PickPlaceMode& m : pick_place_modes(as_pick_place(problem))) codes.push_back(encode(m));
    return codes;
  }
  std::vector<double> mode_seed(const Problem& problem, int code, PhiloxStream& rng) const override {
    DGCS_CHECK(code >= 0 && code < 36, "pick-place: mode code out of range");
    return sample_pick_place_seed(as_pick_place(problem), decode(code), rng);
  }
  int classify_mode(const Problem& problem, const double* x) const override {
    return encode(classify_pick_place_mode(as_pick_place(problem), x));
  }
  void draw_solution(ScenePicture& picture, const Problem& problem, const double* x, Rgb color) const override {
    draw_pick_place_solution(picture, as_pick_place(problem), x, color);
  }
  std::string solution_legend() const override { return "arm at pick: faint, at place: strong"; }
};

}  // namespace

const TaskSpec& pick_place_task() {
  static const PickPlaceTask task;
  return task;
}

}  // namespace dgcs
