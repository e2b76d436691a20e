// The Panda model: forward kinematics against known poses, Jacobians against central
// differences (fixed and mobile base, random configurations and near the joint limits).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dgcs/math/philox.h"
#include "dgcs/robot/panda.h"

using namespace dgcs;

namespace {

panda::Kinematics<double> fk(const std::vector<double>& q, const double* base = nullptr) {
  panda::Kinematics<double> k;
  forward_kinematics(q.data(), base, Posed::identity(), k);
  return k;
}

std::vector<double> random_q(PhiloxStream& rng, double inset = 0) {
  std::vector<double> q(7);
  for (int i = 0; i < 7; ++i) q[i] = rng.uniform(panda::kJointLower[i] + inset, panda::kJointUpper[i] - inset);
  return q;
}

}  // namespace

TEST(Panda, ReadyPoseTcpIsAtKnownPointPointingDown) {
  const std::vector<double> q(panda::kReady, panda::kReady + 7);
  const auto k = fk(q);
  const Posed& X = k.X_W[panda::kTcp];
  EXPECT_NEAR(X.p.x, 0.3069, 1e-4);
  EXPECT_NEAR(X.p.y, 0.0, 1e-9);
  EXPECT_NEAR(X.p.z, 0.4869, 1e-4);
  // pointing down: the TCP's z axis is -z of the world
  EXPECT_NEAR(X.R.col(2).z, -1.0, 1e-9);
  // the flange is 0.1034 m above the TCP, the hand rotated -pi/4 from the flange
  EXPECT_NEAR(norm(k.X_W[panda::kFlange].p - X.p), panda::kTcpOffset, 1e-12);
  const Vec3d xf = k.X_W[panda::kFlange].R.col(0), xh = k.X_W[panda::kHand].R.col(0);
  EXPECT_NEAR(dot(xf, xh), std::cos(panda::kHandYaw), 1e-12);
}

TEST(Panda, ZeroConfigurationMatchesTheDhTable) {
  const auto k = fk(std::vector<double>(7, 0.0));
  // at q = 0 the arm stands up: flange at x = 0.088, z = 0.333 + 0.316 + 0.384 - 0.107
  const Posed& F = k.X_W[panda::kFlange];
  EXPECT_NEAR(F.p.x, 0.088, 1e-12);
  EXPECT_NEAR(F.p.y, 0.0, 1e-12);
  EXPECT_NEAR(F.p.z, 0.333 + 0.316 + 0.384 - 0.107, 1e-12);
  EXPECT_NEAR(F.R.col(2).z, -1.0, 1e-12);
}

TEST(Panda, QuaternionsAgreeWithRotationMatrices) {
  PhiloxStream rng(3, 0);
  for (int trial = 0; trial < 50; ++trial) {
    const auto k = fk(random_q(rng));
    for (int f = 0; f < panda::kNumFrames; ++f) {
      const Mat3d R = to_matrix(k.quat_W[f]);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) ASSERT_NEAR(R.m[i][j], k.X_W[f].R.m[i][j], 1e-12) << "frame " << f;
    }
  }
}

// Central differences of the TCP point, every frame's origin and every sphere's centre, and
// of orientations (omega = 2 vec(dq conj(q))), with a fixed and with a mobile base.
void check_jacobians(const std::vector<double>& q, const double* base) {
  const int nb = base ? 3 : 0;
  const int ndof = nb + 7;
  std::vector<double> v(ndof);
  for (int i = 0; i < nb; ++i) v[i] = base[i];
  for (int i = 0; i < 7; ++i) v[nb + i] = q[i];
  auto eval = [&](const std::vector<double>& vv) {
    panda::Kinematics<double> k;
    forward_kinematics(vv.data() + nb, nb ? vv.data() : nullptr, Posed::identity(), k);
    return k;
  };
  const auto k = eval(v);
  const double h = 1e-6;
  for (int d = 0; d < ndof; ++d) {
    auto vp = v, vm = v;
    vp[d] += h;
    vm[d] -= h;
    const auto kp = eval(vp), km = eval(vm);
    for (int f = 0; f < panda::kNumFrames; ++f) {
      Vec3d cols[panda::kMaxDof], w[panda::kMaxDof];
      point_jacobian(k, f, k.X_W[f].p, cols);
      rotation_jacobian(k, f, w);
      const Vec3d fd = (1.0 / (2 * h)) * (kp.X_W[f].p - km.X_W[f].p);
      for (int r = 0; r < 3; ++r) ASSERT_NEAR(cols[d][r], fd[r], 1e-7) << "frame " << f << " dof " << d;
      const Quatd dq{(kp.quat_W[f].w - km.quat_W[f].w) / (2 * h), (kp.quat_W[f].x - km.quat_W[f].x) / (2 * h),
                     (kp.quat_W[f].y - km.quat_W[f].y) / (2 * h), (kp.quat_W[f].z - km.quat_W[f].z) / (2 * h)};
      const Quatd om = dq * conj(k.quat_W[f]);
      for (int r = 0; r < 3; ++r) ASSERT_NEAR(w[d][r], 2 * om.vec()[r], 1e-7) << "frame " << f << " dof " << d;
    }
    for (int s = 0; s < panda::kNumSpheres; ++s) {
      const auto& sp = panda::kSpheres[s];
      const Vec3d c = panda::sphere_center_local(sp, 0.04);
      Vec3d cols[panda::kMaxDof];
      point_jacobian(k, sp.frame, k.X_W[sp.frame] * c, cols);
      const Vec3d fd = (1.0 / (2 * h)) * (kp.X_W[sp.frame] * c - km.X_W[sp.frame] * c);
      for (int r = 0; r < 3; ++r) ASSERT_NEAR(cols[d][r], fd[r], 1e-7) << "sphere " << s << " dof " << d;
    }
  }
}

TEST(Panda, JacobiansMatchCentralDifferencesFixedBase) {
  PhiloxStream rng(11, 0);
  for (int trial = 0; trial < 30; ++trial) check_jacobians(random_q(rng), nullptr);
}

TEST(Panda, JacobiansMatchCentralDifferencesNearJointLimits) {
  PhiloxStream rng(12, 0);
  for (int trial = 0; trial < 20; ++trial) {
    auto q = random_q(rng);
    for (int i = 0; i < 7; ++i) q[i] = (rng.uniform() < 0.5 ? panda::kJointLower[i] + 1e-4 : panda::kJointUpper[i] - 1e-4);
    check_jacobians(q, nullptr);
  }
}

TEST(Panda, JacobiansMatchCentralDifferencesMobileBase) {
  PhiloxStream rng(13, 0);
  for (int trial = 0; trial < 20; ++trial) {
    const double base[3] = {rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3.1, 3.1)};
    check_jacobians(random_q(rng), base);
  }
}

TEST(Panda, MobileBaseMovesTheWholeArm) {
  const std::vector<double> q(panda::kReady, panda::kReady + 7);
  const double base[3] = {0.5, -0.2, 1.5707963267948966};
  const auto k0 = fk(q), k1 = fk(q, base);
  // the TCP turns by 90 degrees about z and moves with the base
  const Vec3d p0 = k0.X_W[panda::kTcp].p, p1 = k1.X_W[panda::kTcp].p;
  EXPECT_NEAR(p1.x, 0.5 - p0.y, 1e-12);
  EXPECT_NEAR(p1.y, -0.2 + p0.x, 1e-12);
  EXPECT_NEAR(p1.z, p0.z, 1e-12);
}

TEST(Panda, SphereTableIsOrderedByBodyAndCoversEveryBody) {
  for (int b = 0; b < panda::kNumBodies; ++b) {
    int begin, end;
    panda::body_spheres(b, begin, end);
    EXPECT_LT(begin, end) << "body " << b << " has no spheres";
  }
  for (int s = 1; s < panda::kNumSpheres; ++s) EXPECT_LE(panda::kSpheres[s - 1].body, panda::kSpheres[s].body);
}
