// The Assembly's own rows (the T: assembly_axis, assembly_axis_sign, assembly_contact,
// assembly_on_face, assembly_height; core/include/dgcs/problem/assembly_eval.h): their Jacobians
// against central differences at random poses, zero on a T built by hand, and each perturbation
// of that T breaks the row it should.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dgcs/math/philox.h"
#include "dgcs/problem/assembly_eval.h"

using namespace dgcs;

namespace {

Quatd random_unit_quat(PhiloxStream& rng) {
  return normalized(Quatd{rng.normal(), rng.normal(), rng.normal(), rng.normal()});
}

assembly::Params<double> t_params() {
  assembly::Params<double> P;
  P.object[0].half = {0.08, 0.02, 0.025};   // the bar: 0.16 x 0.04 x 0.05
  P.object[1].half = {0.06, 0.022, 0.018};  // the stem
  P.contact_half_x = 0.04;
  P.contact_half_z = 0.015;
  P.table_top_z = 0.0;
  P.height_min = 0.1;
  P.height_max = 0.8;
  return P;
}

// The five T blocks as one function of (p_1, p_2): 10 rows, Jacobian 10 x 14 (height: p_1 only,
// written into the p_1 columns).
void t_rows(const assembly::Params<double>& P, const double* x, double* f, double* J) {
  const int ld = 14;
  double* Jr = J;
  assembly::assembly_axis_rows(x, x + 7, f, Jr, ld, 0, 7);
  assembly::assembly_axis_sign_row(x, x + 7, f + 2, J ? J + 2 * ld : nullptr, ld, 0, 7);
  assembly::assembly_contact_row(P, x, x + 7, f + 3, J ? J + 3 * ld : nullptr, ld, 0, 7);
  assembly::assembly_on_face_rows(P, x, x + 7, f + 4, J ? J + 4 * ld : nullptr, ld, 0, 7);
  assembly::assembly_height_rows(P, x, f + 8, J ? J + 8 * ld : nullptr, ld, 0);
}

// A T by hand: object 1 at (0.1, -0.2, 0.3) turned by a random rotation, object 2 perpendicular
// on its +y face, spun by `spin` about the normal, its axis at (ux, h1y, uz) in object 1's frame.
std::vector<double> hand_made_t(const assembly::Params<double>& P, Quatd q1, double spin, double ux, double uz) {
  const Vec3d h1 = P.object[0].half, h2 = P.object[1].half;
  const Posed X_W1 = pose_from(Vec3d{0.1, -0.2, 0.3}, q1);
  // object 2's axes in object 1's frame: x -> +y1, y -> -x1, z -> +z1, then spun about y1
  const Mat3d R0{{{0, -1, 0}, {1, 0, 0}, {0, 0, 1}}};
  const Mat3d R_12 = to_matrix(quat_axis_angle(Vec3d{0, 1, 0}, spin)) * R0;
  const Vec3d c_1{ux, h1.y + h2.x, uz};  // object 2's centre: the end face's centre + h2x along y1
  const Posed X_W2 = X_W1 * Posed{R_12, c_1};
  const Quatd q2 = to_quat(X_W2.R);
  return {X_W1.p.x, X_W1.p.y, X_W1.p.z, q1.w, q1.x, q1.y, q1.z,
          X_W2.p.x, X_W2.p.y, X_W2.p.z, q2.w, q2.x, q2.y, q2.z};
}

}  // namespace

TEST(AssemblyTRows, JacobianMatchesCentralDifferences) {
  const auto P = t_params();
  PhiloxStream rng(31, 0);
  double worst = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> x(14);
    for (int k = 0; k < 2; ++k) {
      for (int i = 0; i < 3; ++i) x[7 * k + i] = rng.uniform(-0.5, 0.5);
      const Quatd q = random_unit_quat(rng);
      const double s = rng.uniform(0.8, 1.2);  // off the unit sphere too: the rows are polynomials
      x[7 * k + 3] = s * q.w; x[7 * k + 4] = s * q.x; x[7 * k + 5] = s * q.y; x[7 * k + 6] = s * q.z;
    }
    // every other trial near a T (the rows' own neighbourhood)
    if (trial % 2) {
      x = hand_made_t(P, random_unit_quat(rng), rng.uniform(-3.1, 3.1), rng.uniform(-0.04, 0.04), rng.uniform(-0.015, 0.015));
      for (auto& v : x) v += rng.uniform(-0.01, 0.01);
    }
    double f[10], J[140] = {}, fp[10], fm[10];
    t_rows(P, x.data(), f, J);
    const double h = 1e-6;
    for (int j = 0; j < 14; ++j) {
      auto xp = x, xm = x;
      xp[j] += h;
      xm[j] -= h;
      t_rows(P, xp.data(), fp, nullptr);
      t_rows(P, xm.data(), fm, nullptr);
      for (int r = 0; r < 10; ++r) {
        const double fd = (fp[r] - fm[r]) / (2 * h);
        const double err = std::abs(fd - J[r * 14 + j]) / (1 + std::abs(fd));
        worst = std::max(worst, err);
        ASSERT_LE(err, 1e-7) << "row " << r << " column " << j << " trial " << trial;
      }
    }
  }
  EXPECT_LT(worst, 1e-7);
}

TEST(AssemblyTRows, HandMadeTSatisfiesEveryRowAndPerturbationsBreakTheRightOne) {
  const auto P = t_params();
  PhiloxStream rng(32, 0);
  for (int trial = 0; trial < 20; ++trial) {
    const Quatd q1 = trial == 0 ? Quatd{1, 0, 0, 0} : random_unit_quat(rng);
    auto x = hand_made_t(P, q1, rng.uniform(-3.1, 3.1), rng.uniform(-0.039, 0.039), rng.uniform(-0.0149, 0.0149));
    double f[10];
    t_rows(P, x.data(), f, nullptr);
    for (int r : {0, 1, 3}) EXPECT_NEAR(f[r], 0.0, 1e-12) << "row " << r;
    EXPECT_NEAR(f[2], -1.0, 1e-12);  // -a_y: object 2's axis is +y1
    for (int r = 4; r < 10; ++r) EXPECT_LT(f[r], 0.0) << "row " << r;
  }
  const auto x0 = hand_made_t(P, normalized(Quatd{0.9, 0.1, -0.2, 0.3}), 0.7, 0.01, -0.005);
  auto eval = [&](const std::vector<double>& x, int r) {
    double f[10];
    t_rows(P, x.data(), f, nullptr);
    return f[r];
  };
  // tilt object 2 about object 1's z: its axis leaves +y1 (assembly_axis row a_x)
  {
    auto x = x0;
    const Quatd q1{x[3], x[4], x[5], x[6]};
    const Quatd dq = quat_axis_angle(to_matrix(q1).col(2), 0.05);
    const Quatd q2 = dq * Quatd{x[10], x[11], x[12], x[13]};
    x[10] = q2.w; x[11] = q2.x; x[12] = q2.y; x[13] = q2.z;
    EXPECT_GT(std::abs(eval(x, 0)), 0.04);
  }
  // turn object 2 around (axis into the bar): assembly_axis_sign > 0, the equalities hold
  {
    auto x = x0;
    const Quatd q1{x[3], x[4], x[5], x[6]};
    const Quatd dq = quat_axis_angle(to_matrix(q1).col(2), panda::kPi);
    const Quatd q2 = dq * Quatd{x[10], x[11], x[12], x[13]};
    x[10] = q2.w; x[11] = q2.x; x[12] = q2.y; x[13] = q2.z;
    EXPECT_NEAR(eval(x, 0), 0.0, 1e-12);
    EXPECT_NEAR(eval(x, 1), 0.0, 1e-12);
    EXPECT_NEAR(eval(x, 2), 1.0, 1e-12);
  }
  // move object 2 off the face along the normal: assembly_contact
  {
    auto x = x0;
    const Vec3d n = to_matrix(Quatd{x[3], x[4], x[5], x[6]}).col(1);
    for (int i = 0; i < 3; ++i) x[7 + i] += 0.01 * n[i];
    EXPECT_NEAR(eval(x, 3), 0.01, 1e-12);
  }
  // slide it along the bar past the middle part: assembly_on_face (row +u_x)
  {
    auto x = x0;
    const Vec3d e = to_matrix(Quatd{x[3], x[4], x[5], x[6]}).col(0);
    for (int i = 0; i < 3; ++i) x[7 + i] += 0.05 * e[i];
    EXPECT_NEAR(eval(x, 4), 0.01 + 0.05 - 0.04, 1e-12);
    EXPECT_NEAR(eval(x, 3), 0.0, 1e-12);
  }
  // object 1 too low: assembly_height
  {
    auto x = x0;
    x[2] = 0.05;
    EXPECT_NEAR(eval(x, 8), 0.05, 1e-12);
  }
}
