// The mode seeders of all three tasks on objects whose faces are too small for the finger pad turned
// 30 degrees: half sides in (pad, sqrt(2) pad], where pad (|cos| + |sin|) > h for some sampled tilts.
// The seeders clamp the tilt (mobile::finger_pad_max_tilt) so that their seeds still hold the whole
// pad on the faces exactly, as they do on the scene distributions' larger objects.
#include <gtest/gtest.h>

#include <cmath>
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

// Every grasp_on_face block of seed x within 1e-9; returns how many seeds were checked.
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

TEST(SmallFaceSeeds, PickPlaceSeedsKeepThePadOnFacesOfHalfSideNineMillimetres) {
  Scene s = sample_pick_place_scene(3);
  s.objects[0].size = {0.019, 0.019, 0.019};  // every half side 9.5 mm: the pad fits up to 12.1 degrees
  s.objects[0].pose.position.z = 0.0095;
  const PickPlaceProblem P(s);
  int n = 0;
  for (const auto& mode : pick_place_modes(P)) {
    PhiloxStream rng(5, uint64_t(n));
    for (int i = 0; i < 6; ++i, ++n) expect_pad_on_faces(P, sample_pick_place_seed(P, mode, rng), mode.label());
  }
  EXPECT_GE(n, 36);
}

TEST(SmallFaceSeeds, HandoverSeedsKeepThePadOnFacesOfHalfSideNineMillimetres) {
  Scene s = sample_handover_scene(2);
  s.objects[0].size = {0.019, 0.019, 0.019};
  s.objects[0].pose.position.z = 0.0095;
  const HandoverProblem P(s);
  int n = 0;
  for (const auto& mode : handover_modes(P)) {
    PhiloxStream rng(6, uint64_t(n));
    for (int i = 0; i < 2; ++i, ++n) expect_pad_on_faces(P, sample_handover_seed(P, mode, rng), mode.label());
  }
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
  int n = 0;
  for (const auto& mode : assembly_modes(P)) {
    PhiloxStream rng(7, uint64_t(n));
    for (int i = 0; i < 2; ++i, ++n) expect_pad_on_faces(P, sample_assembly_seed(P, mode, rng), "assembly mode");
  }
  EXPECT_GE(n, 8);
}

}  // namespace
}  // namespace dgcs
