// The mode seeders of all three tasks on objects whose faces are too small for the finger pad turned
// 30 degrees: half sides in (pad, sqrt(2) pad], where pad (|cos| + |sin|) > h for some sampled tilts.
// The seeders clamp the tilt (mobile::finger_pad_max_tilt) so that their seeds still hold the whole
// pad on the faces exactly, as they do on the scene distributions' larger objects.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "dgcs/problem/assembly_problem.h"
#include "dgcs/problem/handover_problem.h"
#include "dgcs/problem/mobile_rows.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/scenes/assembly_sampler.h"
#include "dgcs/scenes/assembly_task.h"
#include "dgcs/scenes/handover_sampler.h"
#include "dgcs/scenes/handover_task.h"
#include "dgcs/scenes/pick_place_modes.h"
#include "dgcs/scenes/pick_place_sampler.h"

namespace dgcs {
namespace {

constexpr double kPad = 0.008;  // the problems' default finger_pad_half

TEST(SmallFaceSeeds, MaxTiltIsWhereThePadJustFits) {
  EXPECT_DOUBLE_EQ(mobile::finger_pad_max_tilt(0.02, kPad), std::atan(1.0));  // any turn fits
  EXPECT_EQ(mobile::finger_pad_max_tilt(0.0079, kPad), 0.0);                 // not even square
  for (double h : {0.0081, 0.0095, 0.0105, 0.0112}) {
    const double t = mobile::finger_pad_max_tilt(h, kPad);
    EXPECT_GT(t, 0.0);
    EXPECT_NEAR(kPad * (std::cos(t) + std::sin(t)), h, 1e-15) << h;  // the pad's reach is the half side
  }
}

// Every grasp_on_face block of seed x within 1e-9 (and at least one such block).
template <class P>
void expect_pad_on_faces(const P& problem, const std::vector<double>& x, const std::string& what) {
  int seen = 0;
  for (const auto& b : check_violation(problem, x.data()).blocks)
    if (b.family == "grasp_on_face") {
      EXPECT_LE(b.max_violation, 1e-9) << what << ": " << b.name;
      ++seen;
    }
  EXPECT_GT(seen, 0) << what;
}

// per_mode seeds of every mode of the problem, each checked by expect_pad_on_faces; returns how many.
template <class P, class Mode, class Sample, class Label>
int check_mode_seeds(const P& problem, const std::vector<Mode>& modes, Sample sample, Label label, int per_mode,
                     std::uint64_t stream) {
  int n = 0;
  for (const Mode& mode : modes) {
    PhiloxStream rng(stream, std::uint64_t(n));
    for (int i = 0; i < per_mode; ++i, ++n) expect_pad_on_faces(problem, sample(problem, mode, rng), label(mode));
  }
  return n;
}

// the scene's objects made cubes of side `side`, resting on the table
Scene with_cube_objects(Scene s, double side) {
  for (auto& o : s.objects) {
    o.size = {side, side, side};
    o.pose.position.z = side / 2;
  }
  return s;
}

TEST(SmallFaceSeeds, PickPlaceSeedsKeepThePadOnFacesOfHalfSideNineMillimetres) {
  // every half side 9.5 mm: the pad fits up to 12.1 degrees
  const PickPlaceProblem P(with_cube_objects(sample_pick_place_scene(3), 0.019));
  const int n = check_mode_seeds(P, pick_place_modes(P), sample_pick_place_seed,
                                 [](const PickPlaceMode& m) { return m.label(); }, 6, 5);
  EXPECT_GE(n, 36);
}

TEST(SmallFaceSeeds, HandoverSeedsKeepThePadOnFacesOfHalfSideNineMillimetres) {
  const HandoverProblem P(with_cube_objects(sample_handover_scene(2), 0.019));
  const int n = check_mode_seeds(P, handover_modes(P), sample_handover_seed,
                                 [](const HandoverMode& m) { return m.label(); }, 2, 6);
  EXPECT_GE(n, 8);
}

TEST(SmallFaceSeeds, AssemblySeedsKeepThePadOnFacesOfHalfSideTenAndAHalfMillimetres) {
  Scene s = sample_assembly_scene(2);
  for (auto& o : s.objects) {
    o.size.y = 0.021;  // the short sides 21 mm (contact_inset needs > 20): the pad fits up to 23.2 degrees (side approaches draw 20-40)
    o.size.z = 0.021;
    o.pose.position.z = 0.0105;
  }
  const AssemblyProblem P(s);
  const int n = check_mode_seeds(P, assembly_modes(P), sample_assembly_seed,
                                 [](const AssemblyMode&) { return std::string("assembly mode"); }, 2, 7);
  EXPECT_GE(n, 8);
}

}  // namespace
}  // namespace dgcs
