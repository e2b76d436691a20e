// The analytic sphere-box signed distance against FCL (the independent reference) and its
// gradient against central differences.
#include <gtest/gtest.h>

#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include "dgcs/math/box_distance.h"
#include "dgcs/math/philox.h"
#include "fixtures.h"

using namespace dgcs;

namespace {

BoxGeom<double> random_box(PhiloxStream& rng) {
  const Quatd q = test::random_quat(rng);
  return {pose_from(Vec3d{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)}, q),
          {rng.uniform(0.01, 0.3), rng.uniform(0.01, 0.3), rng.uniform(0.01, 0.3)}};
}

fcl::Transform3d to_fcl(const Posed& X) {
  fcl::Transform3d T = fcl::Transform3d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) T.linear()(i, j) = X.R.m[i][j];
    T.translation()(i) = X.p[i];
  }
  return T;
}

// FCL's signed distance of a sphere and a box: the distance when apart, minus the penetration
// depth when they overlap.
double fcl_signed_distance(const BoxGeom<double>& b, Vec3d c, double r) {
  auto box = std::make_shared<fcl::Boxd>(2 * b.half_size.x, 2 * b.half_size.y, 2 * b.half_size.z);
  auto sph = std::make_shared<fcl::Sphered>(r);
  fcl::CollisionObjectd ob(box, to_fcl(b.X_WB));
  fcl::Transform3d Ts = fcl::Transform3d::Identity();
  Ts.translation() << c.x, c.y, c.z;
  fcl::CollisionObjectd os(sph, Ts);
  fcl::CollisionRequestd creq(1, true);
  fcl::CollisionResultd cres;
  fcl::collide(&ob, &os, creq, cres);
  if (cres.isCollision()) return -cres.getContact(0).penetration_depth;
  fcl::DistanceRequestd dreq;
  fcl::DistanceResultd dres;
  fcl::distance(&ob, &os, dreq, dres);
  return dres.min_distance;
}

}  // namespace

TEST(BoxDistance, AgreesWithFclOutsideAndInside) {
  PhiloxStream rng(31, 0);
  int apart = 0, overlapping = 0, centre_inside = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const auto b = random_box(rng);
    const Vec3d c = b.X_WB.p + Vec3d{rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4)};
    const double r = rng.uniform(0.005, 0.08);
    Vec3d g;
    const double d = point_box_distance(b, c, g) - r;
    const double ref = fcl_signed_distance(b, c, r);
    // FCL's distance between separated convex shapes comes from GJK (tolerance ~1e-6);
    // its sphere-box penetration is exact.
    ASSERT_NEAR(d, ref, 2e-6) << "trial " << trial;
    (d > 0 ? apart : overlapping)++;
    centre_inside += d + r < 0;
  }
  // both cases were exercised, centres inside the box too
  EXPECT_GT(apart, 500);
  EXPECT_GT(overlapping, 300);
  EXPECT_GT(centre_inside, 50);
}

TEST(BoxDistance, GradientMatchesCentralDifferences) {
  PhiloxStream rng(32, 0);
  for (int trial = 0; trial < 2000; ++trial) {
    const auto b = random_box(rng);
    const Vec3d c = b.X_WB.p + Vec3d{rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4)};
    Vec3d g, gd;
    point_box_distance(b, c, g);
    EXPECT_NEAR(norm(g), 1.0, 1e-12);
    const double h = 1e-7;
    for (int i = 0; i < 3; ++i) {
      Vec3d cp = c, cm = c;
      cp[i] += h;
      cm[i] -= h;
      const double fd = (point_box_distance(b, cp, gd) - point_box_distance(b, cm, gd)) / (2 * h);
      // inside, the distance is a max over faces: at a tie the gradient is one face's
      if (std::abs(fd - g[i]) > 1e-6) {
        const double fwd = (point_box_distance(b, cp, gd) - point_box_distance(b, c, gd)) / h;
        const double bwd = (point_box_distance(b, c, gd) - point_box_distance(b, cm, gd)) / h;
        EXPECT_TRUE(std::abs(fwd - g[i]) < 1e-5 || std::abs(bwd - g[i]) < 1e-5) << "trial " << trial;
      }
    }
  }
}
