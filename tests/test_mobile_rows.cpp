// The rows shared by the two-robot tasks (mobile_rows.h): every function's Jacobian against
// central differences in double at random points (the mobile base's columns included), values
// against a direct computation, float against double.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "dgcs/math/philox.h"
#include "dgcs/problem/mobile_rows.h"
#include "jacobian_check.h"

using namespace dgcs;
using namespace dgcs::mobile;

namespace {

// The test's variable vector: r_a (3), q_a (7), r_b (3), q_b (7), t (7), p (7).
constexpr int kRa = 0, kQa = 3, kRb = 10, kQb = 13, kT = 20, kP = 27, kN = 34;

Quatd random_quat(PhiloxStream& rng) { return normalized(Quatd{rng.normal(), rng.normal(), rng.normal(), rng.normal()}); }

std::vector<double> random_x(PhiloxStream& rng, double quat_scale_spread = 0.05) {
  std::vector<double> x(kN);
  x[kRa + 0] = rng.uniform(-0.9, -0.5);
  x[kRa + 1] = rng.uniform(-0.5, 0.5);
  x[kRa + 2] = rng.uniform(-3.0, 3.0);
  x[kRb + 0] = rng.uniform(0.5, 0.9);
  x[kRb + 1] = rng.uniform(-0.5, 0.5);
  x[kRb + 2] = rng.uniform(-3.0, 3.0);
  for (int i = 0; i < 7; ++i) {
    x[kQa + i] = rng.uniform(panda::kJointLower[i], panda::kJointUpper[i]);
    x[kQb + i] = rng.uniform(panda::kJointLower[i], panda::kJointUpper[i]);
  }
  for (int i = 0; i < 3; ++i) x[kT + i] = rng.uniform(-0.04, 0.04);
  for (int v : {kT, kP}) {
    const Quatd q = random_quat(rng);
    const double s = rng.uniform(1 - quat_scale_spread, 1 + quat_scale_spread);
    x[v + 3] = s * q.w; x[v + 4] = s * q.x; x[v + 5] = s * q.y; x[v + 6] = s * q.z;
  }
  x[kP + 0] = rng.uniform(-0.3, 0.3);
  x[kP + 1] = rng.uniform(-0.3, 0.3);
  x[kP + 2] = rng.uniform(0.1, 0.5);
  return x;
}

template <class T>
struct Arms {
  ArmGeom<T> A = make_arm_geom<T>(Pose<T>::identity());
  ArmGeom<T> B = make_arm_geom<T>(Pose<T>{rot_z(T(0.3)), {T(0.02), T(-0.01), T(0.05)}});  // a non-trivial mount
  ObjectGeom<T> O = make_object_geom<T>(Vec3<T>{T(0.05), T(0.06), T(0.12)}, T(0.005), T(0.008));
};

BoxGeom<double> some_box() {
  return {Posed{to_matrix(quat_from_yaw(0.4)), {0.1, -0.05, 0.2}}, {0.15, 0.1, 0.2}};
}
BoxGeom<double> table() { return {Posed{Mat3d::identity(), {0, 0, -0.025}}, {0.4, 0.8, 0.025}}; }

// Every function under test as rows(x) -> f, J (ld = kN, zeroed by the caller).
using RowFn = std::function<void(const double* x, double* f, double* J)>;
struct Case {
  std::string name;
  int rows;
  RowFn fn;
};

std::vector<Case> cases(const Arms<double>& G) {
  const double op = 0.05, mg = 0.01;
  const BoxGeom<double> box = some_box(), tab = table();
  auto fk = [&G](const double* x, int arm, panda::Kinematics<double>& k) {
    mobile_fk(arm == 0 ? G.A : G.B, x + (arm == 0 ? kRa : kRb), x + (arm == 0 ? kQa : kQb), k);
  };
  const Posed X_WO{to_matrix(quat_from_yaw(-0.7)), {0.1, 0.2, 0.3}};
  std::vector<Case> c;
  c.push_back({"grasp_axis_rows", 2, [&G](const double* x, double* f, double* J) {
                 grasp_axis_rows(G.O, x + kT, f, J, kN, kT);
               }});
  c.push_back({"grasp_center_row", 1, [&G](const double* x, double* f, double* J) {
                 grasp_center_row(G.O, x + kT, f, J, kN, kT);
               }});
  c.push_back({"grasp_on_face_rows", 2, [&G](const double* x, double* f, double* J) {
                 grasp_on_face_rows(G.O, 0.008, x + kT, f, J, kN, kT);
               }});
  c.push_back({"grasp_palm_clear_row", 1, [&G, mg](const double* x, double* f, double* J) {
                 grasp_palm_clear_row(G.O, G.A, mg, x + kT, f, J, kN, kT);
               }});
  for (int arm = 0; arm < 2; ++arm) {
    const int cr = arm == 0 ? kRa : kRb, cq = arm == 0 ? kQa : kQb;
    const std::string s = arm == 0 ? "[A]" : "[B]";
    c.push_back({"tcp_position_rows(p)" + s, 3, [=](const double* x, double* f, double* J) {
                   panda::Kinematics<double> k;
                   fk(x, arm, k);
                   tcp_position_rows(k, x + kP, Posed::identity(), x + kT, f, J, kN, cr, cq, kT, kP);
                 }});
    c.push_back({"tcp_position_rows(X_WO)" + s, 3, [=](const double* x, double* f, double* J) {
                   panda::Kinematics<double> k;
                   fk(x, arm, k);
                   tcp_position_rows(k, static_cast<const double*>(nullptr), X_WO, x + kT, f, J, kN, cr, cq, kT, -1);
                 }});
    c.push_back({"tcp_orientation_rows(p)" + s, 3, [=](const double* x, double* f, double* J) {
                   panda::Kinematics<double> k;
                   fk(x, arm, k);
                   tcp_orientation_rows(k, x + kP, Posed::identity(), x + kT, f, J, kN, cr, cq, kT, kP);
                 }});
    c.push_back({"tcp_orientation_rows(X_WO)" + s, 3, [=](const double* x, double* f, double* J) {
                   panda::Kinematics<double> k;
                   fk(x, arm, k);
                   tcp_orientation_rows(k, static_cast<const double*>(nullptr), X_WO, x + kT, f, J, kN, cr, cq, kT, -1);
                 }});
    for (int mask : {kAllBodies, kArmOnlyBodies}) {
      const std::string m = mask == kAllBodies ? "all" : "arm";
      c.push_back({"arm_box_row[" + m + "]" + s, 1, [=, &G](const double* x, double* f, double* J) {
                     panda::Kinematics<double> k;
                     fk(x, arm, k);
                     arm_box_row(arm == 0 ? G.A : G.B, k, mask, op, box, mg, f, J, kN, cr, cq);
                   }});
      c.push_back({"arm_moving_box_row[" + m + "]" + s, 1, [=, &G](const double* x, double* f, double* J) {
                     panda::Kinematics<double> k;
                     fk(x, arm, k);
                     arm_moving_box_row(arm == 0 ? G.A : G.B, k, mask, op, Vec3d{0.1, 0.15, 0.2}, x + kP, mg, f, J,
                                        kN, cr, cq, kP);
                   }});
    }
  }
  for (int arm = 0; arm < 2; ++arm)
    for (int mask : {kAbovePlaneBodies, kAllBodies}) {
      const int cr = arm == 0 ? kRa : kRb, cq = arm == 0 ? kQa : kQb;
      const std::string name = std::string("arm_above_plane_row[") + (mask == kAllBodies ? "all" : "link2-7") +
                               "]" + (arm == 0 ? "[A]" : "[B]");
      c.push_back({name, 1, [=, &G](const double* x, double* f, double* J) {
                     panda::Kinematics<double> k;
                     fk(x, arm, k);
                     arm_above_plane_row(arm == 0 ? G.A : G.B, k, mask, op, 0.02, mg, f, J, kN, cr, cq);
                   }});
    }
  for (int mask : {kAllBodies, kArmOnlyBodies}) {
    c.push_back({std::string("arm_arm_row") + (mask == kAllBodies ? "[all]" : "[arm]"), 1,
                 [=, &G](const double* x, double* f, double* J) {
                   panda::Kinematics<double> ka, kb;
                   fk(x, 0, ka);
                   fk(x, 1, kb);
                   arm_arm_row(G.A, ka, mask, op, G.B, kb, kAllBodies, 0.03, mg, f, J, kN, kRa, kQa, kRb, kQb);
                 }});
  }
  for (int arm = 0; arm < 2; ++arm) {
    const int cr = arm == 0 ? kRa : kRb, cq = arm == 0 ? kQa : kQb;
    const std::string sfx = arm == 0 ? "[A]" : "[B]";
    c.push_back({"arm_self_row" + sfx, 1, [=, &G](const double* x, double* f, double* J) {
                   panda::Kinematics<double> k;
                   fk(x, arm, k);
                   arm_self_row(arm == 0 ? G.A : G.B, k, op, 0.0, f, J, kN, cr, cq);
                 }});
    c.push_back({"arm_above_plane_row[hand]" + sfx, 1, [=, &G](const double* x, double* f, double* J) {
                   panda::Kinematics<double> k;
                   fk(x, arm, k);
                   arm_above_plane_row(arm == 0 ? G.A : G.B, k, kHandBodies, op, 0.02, 0.0, f, J, kN, cr, cq);
                 }});
  }
  c.push_back({"footprint_in_goal_rows", 4, [=, &G](const double* x, double* f, double* J) {
                 const Posed X_WG{to_matrix(quat_from_yaw(0.6)), {0.05, -0.1, 0.0}};
                 const double gh[2] = {0.08, 0.05};
                 footprint_in_goal_rows(G.O.half, X_WG, gh, x + kP, f, J, kN, kP);
               }});
  c.push_back({"object_box_row_table", 1, [=, &G](const double* x, double* f, double* J) {
                 object_box_row(G.O, x + kP, tab, mg, f, J, kN, kP);
               }});
  c.push_back({"object_box_row", 1, [=, &G](const double* x, double* f, double* J) {
                 object_box_row(G.O, x + kP, box, mg, f, J, kN, kP);
               }});
  c.push_back({"base_box_row[A]", 1, [=](const double* x, double* f, double* J) {
                 base_box_row(x + kRa, kBaseRadius, tab, mg, f, J, kN, kRa);
               }});
  c.push_back({"base_box_row[B, rotated box]", 1, [=](const double* x, double* f, double* J) {
                 base_box_row(x + kRb, kBaseRadius, box, mg, f, J, kN, kRb);
               }});
  c.push_back({"base_base_row", 1, [=](const double* x, double* f, double* J) {
                 base_base_row(x + kRa, x + kRb, kBaseRadius, mg, f, J, kN, kRa, kRb);
               }});
  return c;
}

struct FdStats {
  int entries = 0, kinks = 0, nonzero_base = 0;
  double worst = 0;
  std::string where;
};

// The rule of tests/jacobian_check.h over every entry of the case's rows (zeros included).
void check_case(const Case& c, const std::vector<double>& x, FdStats& st) {
  const int m = c.rows;
  std::vector<double> f(m), J(m * kN, 0.0);
  c.fn(x.data(), f.data(), J.data());
  std::vector<int> rows, cols;
  for (int r = 0; r < m; ++r)
    for (int j = 0; j < kN; ++j) {
      rows.push_back(r);
      cols.push_back(j);
      const bool base = (j >= kRa && j < kRa + 3) || (j >= kRb && j < kRb + 3);
      if (base && J[r * kN + j] != 0) ++st.nonzero_base;
    }
  const auto res = test::check_fd_entries(
      [&c](const double* xx, double* ff) { c.fn(xx, ff, static_cast<double*>(nullptr)); },
      x, m, rows, cols, J);
  st.entries += res.entries;
  st.kinks += res.kinks;
  if (res.worst > st.worst) {
    st.worst = res.worst;
    st.where = c.name + " row " + std::to_string(res.worst_row) + " column " + std::to_string(res.worst_col);
  }
}

}  // namespace

TEST(MobileRows, JacobiansMatchCentralDifferencesAtRandomPoints) {
  const Arms<double> G;
  const auto cs = cases(G);
  PhiloxStream rng(71, 0);
  for (const Case& c : cs) {
    FdStats st;
    for (int trial = 0; trial < 30; ++trial) check_case(c, random_x(rng), st);
    EXPECT_LE(st.worst, 1e-5) << st.where;
    EXPECT_LE(st.kinks, st.entries / 50 + 1) << c.name << ": " << st.kinks << " of " << st.entries << " at a kink";
    // the base columns are really exercised where a row depends on a base (not a height: the
    // planar base moves no point up or down, arm_above_plane_row's base columns are zero, and
    // checked to be by the differences above)
    if (c.name.rfind("grasp", 0) != 0 && c.name.rfind("object_box_row", 0) != 0 &&
        c.name.rfind("arm_above_plane", 0) != 0 && c.name.rfind("arm_self_row", 0) != 0 &&
        c.name.rfind("footprint", 0) != 0) {  // arm_self_row: both spheres move with the base, its columns cancel
      EXPECT_GT(st.nonzero_base, 0) << c.name << ": no base derivative was ever non-zero";
    }
  }
}

TEST(MobileRows, JacobiansMatchNearContact) {
  // bases close to each other and to the table, arms near each other and the boxes: the
  // nearest-pair rows switch often here, the one-sided rule must hold everywhere
  const Arms<double> G;
  const auto cs = cases(G);
  PhiloxStream rng(72, 0);
  for (const Case& c : cs) {
    if (c.name.rfind("arm_arm", 0) != 0 && c.name.rfind("base", 0) != 0 && c.name.rfind("arm_moving", 0) != 0) continue;
    FdStats st;
    for (int trial = 0; trial < 30; ++trial) {
      auto x = random_x(rng);
      x[kRa + 0] = rng.uniform(-0.45, -0.1);
      x[kRb + 0] = x[kRa + 0] + rng.uniform(0.2, 0.6);
      x[kRb + 1] = x[kRa + 1] + rng.uniform(-0.2, 0.2);
      x[kP + 0] = x[kRa + 0] + rng.uniform(-0.2, 0.4);
      x[kP + 1] = x[kRa + 1] + rng.uniform(-0.2, 0.2);
      check_case(c, x, st);
    }
    EXPECT_LE(st.worst, 1e-5) << st.where;
  }
}

TEST(MobileRows, ObjectRowMeasuresTheBoxCornerAndItsJacobianHoldsNearTheTable) {
  // the object's body diagonal vertical, its lowest corner 4 mm into the table top: the spheres
  // alone (radius half the smallest side) left that corner ~0.73 r outside every sphere and the
  // row feasible with a 10 mm margin; the corner is nearest now, the row value exact
  const Arms<double> G;
  const BoxGeom<double> tab = table();
  const Vec3d h = G.O.half, u = (1 / norm(h)) * h;  // the diagonal's direction (+ corner)
  const Vec3d axis = cross(u, Vec3d{0, 0, -1});  // turns the + corner straight down
  const Quatd q = quat_axis_angle((1 / norm(axis)) * axis, std::acos(-u.z));
  for (const double depth : {0.004, 0.0, -0.003}) {  // into the table, touching, above it
    const std::vector<double> p = {0.1, 0.2, norm(h) - depth, q.w, q.x, q.y, q.z};
    for (const double margin : {0.0, 0.01}) {
      double f;
      object_box_row(G.O, p.data(), tab, margin, &f, static_cast<double*>(nullptr), 7, 0);
      EXPECT_NEAR(f, margin + depth, 1e-12) << "depth " << depth << " margin " << margin;
    }
  }
  {
    const std::vector<double> p = {0.1, 0.2, norm(h) - 0.004, q.w, q.x, q.y, q.z};
    double f;
    object_box_row(G.O, p.data(), tab, 0.01, &f, static_cast<double*>(nullptr), 7, 0);
    EXPECT_GT(f, 0.0) << "a corner 4 mm into the table is infeasible";
  }
  // the Jacobian where the nearest point switches between corners and spheres: random
  // orientations, the object's lowest point within +-1 cm of the table top
  Case c;
  for (const Case& k : cases(G))
    if (k.name == "object_box_row_table") c = k;
  ASSERT_EQ(c.name, "object_box_row_table");
  PhiloxStream rng(75, 0);
  FdStats st;
  for (int trial = 0; trial < 60; ++trial) {
    auto x = random_x(rng);
    const Quatd qp = normalized(Quatd{x[kP + 3], x[kP + 4], x[kP + 5], x[kP + 6]});
    const Mat3d R = to_matrix(qp);
    double low = 0;  // the lowest corner's height below the centre
    for (int k = 0; k < 3; ++k) low += std::abs(R.m[2][k]) * h[k];
    x[kP + 2] = low + rng.uniform(-0.01, 0.01);
    check_case(c, x, st);
  }
  EXPECT_LE(st.worst, 1e-5) << st.where;
  EXPECT_LE(st.kinks, st.entries / 20 + 1) << st.kinks << " of " << st.entries << " at a kink";
}

TEST(MobileRows, ForwardKinematicsIsTheFixedArmOnTheMovedBase) {
  const Arms<double> G;
  PhiloxStream rng(73, 0);
  for (int trial = 0; trial < 20; ++trial) {
    const auto x = random_x(rng);
    panda::Kinematics<double> km, kf;
    mobile_fk(G.B, x.data() + kRb, x.data() + kQb, km);
    EXPECT_EQ(km.n_base, 3);
    const Posed X_W_B{rot_z(x[kRb + 2]), {x[kRb], x[kRb + 1], 0.0}};
    forward_kinematics(x.data() + kQb, static_cast<const double*>(nullptr), X_W_B * G.B.X_mount, kf);
    for (int fr = 0; fr < panda::kNumFrames; ++fr)
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(km.X_W[fr].p[i], kf.X_W[fr].p[i], 1e-12);
        for (int j = 0; j < 3; ++j) EXPECT_NEAR(km.X_W[fr].R.m[i][j], kf.X_W[fr].R.m[i][j], 1e-12);
      }
    // a sphere: the table entry moved by the frame (fingers by half the opening)
    for (int s : {0, 20, panda::kNumSpheres - 1}) {
      const panda::Sphere& sp = panda::kSpheres[s];
      const Vec3d c = kf.X_W[sp.frame] * panda::sphere_center_local(sp, 0.04);
      const Vec3d w = arm_sphere_world(G.B, km, s, 0.04);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(w[i], c[i], 1e-12);
    }
  }
}

TEST(MobileRows, CollisionValuesMatchABruteForceComputation) {
  const Arms<double> G;
  PhiloxStream rng(74, 0);
  const BoxGeom<double> box = some_box();
  for (int trial = 0; trial < 20; ++trial) {
    const auto x = random_x(rng);
    panda::Kinematics<double> ka, kb;
    mobile_fk(G.A, x.data() + kRa, x.data() + kQa, ka);
    mobile_fk(G.B, x.data() + kRb, x.data() + kQb, kb);
    auto world = [](const panda::Kinematics<double>& k, int s, double op) {
      return k.X_W[panda::kSpheres[s].frame] * panda::sphere_center_local(panda::kSpheres[s], op);
    };
    // arm vs fixed box, arm links only
    double best = 1e30;
    for (int s = 0; s < panda::kNumSpheres; ++s) {
      if (panda::kSpheres[s].body >= panda::kBodyHand) continue;
      Vec3d g;
      best = std::min(best, point_box_distance(box, world(ka, s, 0.05), g) - panda::kSpheres[s].radius);
    }
    double f;
    arm_box_row(G.A, ka, kArmOnlyBodies, 0.05, box, 0.01, &f, static_cast<double*>(nullptr), kN, kRa, kQa);
    EXPECT_NEAR(f, 0.01 - best, 1e-12);
    // arm vs moving box (unit quaternion: the box at pose_from(p))
    Quatd qp = normalized(Quatd{x[kP + 3], x[kP + 4], x[kP + 5], x[kP + 6]});
    std::vector<double> p = {x[kP], x[kP + 1], x[kP + 2], qp.w, qp.x, qp.y, qp.z};
    const BoxGeom<double> moving{pose_from(Vec3d{p[0], p[1], p[2]}, qp), {0.1, 0.15, 0.2}};
    best = 1e30;
    for (int s = 0; s < panda::kNumSpheres; ++s) {
      Vec3d g;
      best = std::min(best, point_box_distance(moving, world(kb, s, 0.02), g) - panda::kSpheres[s].radius);
    }
    arm_moving_box_row(G.B, kb, kAllBodies, 0.02, Vec3d{0.1, 0.15, 0.2}, p.data(), 0.01, &f,
                       static_cast<double*>(nullptr), kN, kRb, kQb, kP);
    EXPECT_NEAR(f, 0.01 - best, 1e-12);
    // arm vs arm: every pair
    best = 1e30;
    for (int i = 0; i < panda::kNumSpheres; ++i)
      for (int j = 0; j < panda::kNumSpheres; ++j)
        best = std::min(best, norm(world(ka, i, 0.05) - world(kb, j, 0.03)) - panda::kSpheres[i].radius -
                                  panda::kSpheres[j].radius);
    arm_arm_row(G.A, ka, kAllBodies, 0.05, G.B, kb, kAllBodies, 0.03, 0.01, &f, static_cast<double*>(nullptr), kN,
                kRa, kQa, kRb, kQb);
    EXPECT_NEAR(f, 0.01 - best, 1e-12);
    // object vs box: its spheres and its 8 corners
    best = 1e30;
    for (int s = 0; s < G.O.n_spheres; ++s) {
      Vec3d g;
      best = std::min(best, point_box_distance(box, pose_from(Vec3d{p[0], p[1], p[2]}, qp) * G.O.sphere_c[s], g) -
                                G.O.sphere_r);
    }
    for (int i = 0; i < 8; ++i) {
      const Vec3d h = G.O.half, corner{i & 1 ? h.x : -h.x, i & 2 ? h.y : -h.y, i & 4 ? h.z : -h.z};
      Vec3d g;
      best = std::min(best, point_box_distance(box, pose_from(Vec3d{p[0], p[1], p[2]}, qp) * corner, g));
    }
    object_box_row(G.O, p.data(), box, 0.01, &f, static_cast<double*>(nullptr), kN, kP);
    EXPECT_NEAR(f, 0.01 - best, 1e-12);
  }
}

TEST(MobileRows, ArmAbovePlaneRowIsTheLowestSphereOfLinks2To7) {
  const Arms<double> G;
  PhiloxStream rng(77, 0);
  int below = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const auto x = random_x(rng);
    panda::Kinematics<double> k;
    mobile_fk(G.B, x.data() + kRb, x.data() + kQb, k);
    const double z_plane = 0.05, margin = 0.01;
    double worst = -1e30;
    for (int s = 0; s < panda::kNumSpheres; ++s) {
      const int body = panda::kSpheres[s].body;
      if (body < 2 || body > 7) continue;  // link2..link7 only
      const Vec3d c = k.X_W[panda::kSpheres[s].frame] * panda::sphere_center_local(panda::kSpheres[s], 0.04);
      worst = std::max(worst, margin + panda::kSpheres[s].radius - (c.z - z_plane));
    }
    double f;
    arm_above_plane_row(G.B, k, kAbovePlaneBodies, 0.04, z_plane, margin, &f, static_cast<double*>(nullptr), kN, kRb,
                        kQb);
    EXPECT_NEAR(f, worst, 1e-12);
    below += f > 0;
  }
  EXPECT_GT(below, 0) << "no random configuration reached below the plane: the test shows nothing";
  // by hand: the ready pose on a base at the origin keeps every link well above link0's plane;
  // folding the shoulder forward (joint 2 at its limit) and the elbow down takes forearm, wrist
  // and hand below it, the hand inside the base's disc
  const ArmGeom<double> A = make_arm_geom<double>(Posed::identity());
  const double r[3] = {0, 0, 0};
  panda::Kinematics<double> k;
  double f;
  mobile_fk(A, r, panda::kReady, k);
  arm_above_plane_row(A, k, kAbovePlaneBodies, 0.04, 0.0, 0.01, &f, static_cast<double*>(nullptr), kN, 0, 3);
  EXPECT_LT(f, -0.1);
  const double q_down[7] = {0, panda::kJointUpper[1], 0, -1.6, 0, 1.0, 0};
  mobile_fk(A, r, q_down, k);
  arm_above_plane_row(A, k, kAbovePlaneBodies, 0.04, 0.0, 0.01, &f, static_cast<double*>(nullptr), kN, 0, 3);
  EXPECT_GT(f, 0.2);
  EXPECT_LT(std::hypot(k.X_W[panda::kTcp].p.x, k.X_W[panda::kTcp].p.y), kBaseRadius);
  EXPECT_LT(k.X_W[panda::kTcp].p.z, -0.05);
  // an empty mask keeps nothing up
  arm_above_plane_row(A, k, 0, 0.04, 0.0, 0.01, &f, static_cast<double*>(nullptr), kN, 0, 3);
  EXPECT_LT(f, -1e20);
  // the mask: links 2-7, not link0/link1 (on the base) or hand/fingers (at the table top)
  EXPECT_EQ(kAbovePlaneBodies, 0xFC);
}

// The Jacobian check itself (tests/jacobian_check.h): a smooth entry off by 5e-5 is a mismatch,
// not a kink (the old rule, "a one-sided difference matches within 1e-4", let it pass); a real
// kink inside [x - h, x + h] is a kink.
TEST(MobileRows, JacobianCheckCatchesAPlantedErrorAndKnowsAKink) {
  const Arms<double> G;
  PhiloxStream rng(78, 0);
  const Case pos{"tcp_position_rows", 3, [&G](const double* x, double* f, double* J) {
                   panda::Kinematics<double> k;
                   mobile_fk(G.A, x + kRa, x + kQa, k);
                   tcp_position_rows(k, x + kP, Posed::identity(), x + kT, f, J, kN, kRa, kQa, kT, kP);
                 }};
  int caught = 0, loophole = 0, trials = 0;
  for (int trial = 0; trial < 10; ++trial) {
    const auto x = random_x(rng);
    std::vector<double> f(3), J(3 * kN, 0.0);
    pos.fn(x.data(), f.data(), J.data());
    std::vector<int> rows, cols;
    for (int r = 0; r < 3; ++r)
      for (int j = 0; j < kN; ++j) {
        rows.push_back(r);
        cols.push_back(j);
      }
    auto values = [&pos](const double* xx, double* ff) { pos.fn(xx, ff, static_cast<double*>(nullptr)); };
    const auto clean = test::check_fd_entries(values, x, 3, rows, cols, J);
    EXPECT_LE(clean.worst, 1e-5);
    const int e = 1 * kN + kQa + 1;  // d tcp_y / d q_2: smooth
    J[e] += 5e-5;
    const auto planted = test::check_fd_entries(values, x, 3, rows, cols, J);
    ++trials;
    caught += planted.worst > 4e-5 && planted.worst_row == 1 && planted.worst_col == kQa + 1;
    // the old rule: a one-sided difference within 1e-4 + 1e-4 |a| would have called it a kink
    const double h = 1e-6;
    auto xp = x, xm = x;
    xp[kQa + 1] += h;
    xm[kQa + 1] -= h;
    std::vector<double> fp(3), fm(3);
    values(xp.data(), fp.data());
    values(xm.data(), fm.data());
    const double one = std::min(std::abs((fp[1] - f[1]) / h - J[e]), std::abs((f[1] - fm[1]) / h - J[e]));
    loophole += one <= 1e-4 + 1e-4 * std::abs(J[e]);
  }
  EXPECT_EQ(caught, trials);
  EXPECT_EQ(loophole, trials) << "the planted error is in the band the old rule let through";
  // a kink: |x - c| with c inside (x, x + h), the analytic value the left side's slope
  double err;
  const double x0 = 0.3, c = 0.3 + 0.4e-6, h = 1e-6;
  auto kinked = [c](double v) { return std::abs(v - c); };
  EXPECT_EQ(test::fd_verdict(-1.0, kinked(x0), kinked(x0 + h), kinked(x0 - h), {}, &err), test::FdVerdict::kKink);
  // the wrong slope at the same kink matches neither side
  EXPECT_EQ(test::fd_verdict(0.5, kinked(x0), kinked(x0 + h), kinked(x0 - h), {}, &err), test::FdVerdict::kMismatch);
  // smooth: sin, the right and a wrong (5e-5) derivative
  EXPECT_EQ(test::fd_verdict(std::cos(x0), std::sin(x0), std::sin(x0 + h), std::sin(x0 - h), {}, &err),
            test::FdVerdict::kMatch);
  EXPECT_EQ(test::fd_verdict(std::cos(x0) + 5e-5, std::sin(x0), std::sin(x0 + h), std::sin(x0 - h), {}, &err),
            test::FdVerdict::kMismatch);
  EXPECT_NEAR(err, 5e-5, 1e-7);
  // a kink of near slopes (1 -+ 3e-5 on either side of x0) passes only once confirmed at h / 10;
  // a strongly curved smooth row (40 x^2 at 1e-3: one-sided differences 8e-5 apart at h) with an
  // entry 4e-5 off (it is the forward difference) looks the same at h and is caught at h / 10
  auto one_entry = [](std::function<double(double)> g, double a, double at) {
    return test::check_fd_entries([g](const double* xx, double* ff) { ff[0] = g(xx[0]); }, {at}, 1, {0}, {0}, {a});
  };
  auto near_kink = [x0](double v) { return v + 3e-5 * std::abs(v - x0); };
  EXPECT_EQ(test::fd_verdict(1 + 3e-5, near_kink(x0), near_kink(x0 + h), near_kink(x0 - h), {}, &err),
            test::FdVerdict::kNearKink);
  test::FdResult k = one_entry(near_kink, 1 + 3e-5, x0);
  EXPECT_EQ(k.kinks, 1);
  EXPECT_EQ(k.worst, 0.0);
  auto curved = [](double v) { return 40 * v * v; };
  const double x1 = 1e-3;
  EXPECT_EQ(test::fd_verdict(80 * x1 + 4e-5, curved(x1), curved(x1 + h), curved(x1 - h), {}, &err),
            test::FdVerdict::kNearKink);
  k = one_entry(curved, 80 * x1 + 4e-5, x1);
  EXPECT_EQ(k.kinks, 0);
  EXPECT_GT(k.worst, 3e-5) << "a wrong entry of a curved smooth row passed as a kink";
  EXPECT_EQ(one_entry(curved, 80 * x1, x1).worst, 0.0);
}

TEST(MobileRows, BaseRowsByHand) {
  const BoxGeom<double> tab = table();
  double f;
  const double r1[3] = {-0.7, 0.1, 1.0};  // 0.3 from the long edge
  base_box_row(r1, 0.25, tab, 0.01, &f, static_cast<double*>(nullptr), 1, 0);
  EXPECT_NEAR(f, 0.01 + 0.25 - 0.3, 1e-15);
  const double r2[3] = {0.7, 1.2, 0.0};  // beyond a corner: (0.3, 0.4) away
  base_box_row(r2, 0.25, tab, 0.01, &f, static_cast<double*>(nullptr), 1, 0);
  EXPECT_NEAR(f, 0.26 - 0.5, 1e-15);
  const double r3[3] = {0.1, 0.0, 0.0};  // under the table: 0.3 inside the nearest edge
  base_box_row(r3, 0.25, tab, 0.01, &f, static_cast<double*>(nullptr), 1, 0);
  EXPECT_NEAR(f, 0.26 + 0.3, 1e-15);
  const double ra[3] = {0, 0, 0}, rb[3] = {0.3, 0.4, 2.0};
  base_base_row(ra, rb, 0.25, 0.01, &f, static_cast<double*>(nullptr), 1, 0, 3);
  EXPECT_NEAR(f, 0.51 - 0.5, 1e-15);
}

TEST(MobileRows, KinematicRowsVanishAtAConsistentGraspAndObjectGeometryIsPickPlaces) {
  const Arms<double> G;
  PhiloxStream rng(75, 0);
  for (int trial = 0; trial < 20; ++trial) {
    auto x = random_x(rng, 0.0);
    panda::Kinematics<double> k;
    mobile_fk(G.A, x.data() + kRa, x.data() + kQa, k);
    const Posed X_OG = pose_from(Vec3d{x[kT], x[kT + 1], x[kT + 2]}, Quatd{x[kT + 3], x[kT + 4], x[kT + 5], x[kT + 6]});
    const Posed X_WO = k.X_W[panda::kTcp] * inverse(X_OG);
    Quatd q = to_quat(X_WO.R);
    if (rng.uniform() < 0.5) q = Quatd{-q.w, -q.x, -q.y, -q.z};  // either sign
    const double p[7] = {X_WO.p.x, X_WO.p.y, X_WO.p.z, q.w, q.x, q.y, q.z};
    double f[3];
    tcp_position_rows(k, p, Posed::identity(), x.data() + kT, f, static_cast<double*>(nullptr), kN, kRa, kQa, kT, kP);
    for (double v : f) EXPECT_NEAR(v, 0.0, 1e-12);
    tcp_orientation_rows(k, p, Posed::identity(), x.data() + kT, f, static_cast<double*>(nullptr), kN, kRa, kQa, kT, kP);
    for (double v : f) EXPECT_NEAR(v, 0.0, 1e-12);
    tcp_position_rows(k, static_cast<const double*>(nullptr), X_WO, x.data() + kT, f, static_cast<double*>(nullptr), kN,
                      kRa, kQa, kT, -1);
    for (double v : f) EXPECT_NEAR(v, 0.0, 1e-12);
    tcp_orientation_rows(k, static_cast<const double*>(nullptr), X_WO, x.data() + kT, f, static_cast<double*>(nullptr),
                         kN, kRa, kQa, kT, -1);
    for (double v : f) EXPECT_NEAR(v, 0.0, 1e-12);
    // a wrong yaw of the base breaks both
    x[kRa + 2] += 0.01;
    mobile_fk(G.A, x.data() + kRa, x.data() + kQa, k);
    tcp_orientation_rows(k, p, Posed::identity(), x.data() + kT, f, static_cast<double*>(nullptr), kN, kRa, kQa, kT, kP);
    EXPECT_GT(std::abs(f[2]), 1e-3 * 0.5 * 0.5);
  }
  // the object: 0.05 x 0.06 x 0.12; graspable along x and y (<= 0.075), not z
  EXPECT_EQ(G.O.graspable[0], 1);
  EXPECT_EQ(G.O.graspable[1], 1);
  EXPECT_EQ(G.O.graspable[2], 0);
  EXPECT_DOUBLE_EQ(G.O.sphere_r, 0.025);
  EXPECT_GT(G.O.n_spheres, 1);
  for (int s = 0; s < G.O.n_spheres; ++s)
    for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(G.O.sphere_c[s][i]) + G.O.sphere_r, G.O.half[i] + 1e-12);
  // a top grasp: fingers closing along y, TCP at the middle, 15 mm below the top
  const Mat3d R_OG{{{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}};  // x, -y, -z: TCP z pointing down
  const Quatd qt = to_quat(R_OG);
  const double t[7] = {0.01, 0.0, 0.06 - 0.015, qt.w, qt.x, qt.y, qt.z};
  EXPECT_EQ(grasp_axis(G.O, t), 1);
  double f[2];
  grasp_axis_rows(G.O, t, f, static_cast<double*>(nullptr), kN, 0);
  EXPECT_NEAR(f[0], 0, 1e-15);
  EXPECT_NEAR(f[1], 0, 1e-15);
  grasp_center_row(G.O, t, f, static_cast<double*>(nullptr), kN, 0);
  EXPECT_EQ(f[0], 0.0);
  grasp_on_face_rows(G.O, 0.008, t, f, static_cast<double*>(nullptr), kN, 0);
  EXPECT_LT(f[0], 0);
  EXPECT_LT(f[1], 0);
  grasp_palm_clear_row(G.O, G.A, 0.01, t, f, static_cast<double*>(nullptr), kN, 0);
  EXPECT_LT(f[0], 0);  // the palm (~0.1 m above the TCP) clears the top
}

// The whole finger pad on the face (issue 12): a 16 mm square turned with the grasp. A grasp
// turned 45 degrees about its closing axis with the TCP 10 mm inside an edge passed the former
// point row (8 mm) but hangs 1.3 mm of its pad over the edge; 12 mm inside it is on the face.
TEST(MobileRows, GraspOnFaceHoldsTheWholeTurnedPad) {
  const Arms<double> G;  // object 0.05 x 0.06 x 0.12: half 0.025, 0.03, 0.06
  const double pad = 0.008;
  auto grasp = [](double turn, double tx, double tz) {  // closing along y, approach -z turned about y
    const Vec3d y_G{0, -1, 0};
    const Vec3d z_G = to_matrix(quat_axis_angle(Vec3d{0, 1, 0}, turn)) * Vec3d{0, 0, -1};
    const Vec3d x_G = cross(y_G, z_G);
    const Quatd q = to_quat(Mat3d{{{x_G.x, y_G.x, z_G.x}, {x_G.y, y_G.y, z_G.y}, {x_G.z, y_G.z, z_G.z}}});
    return std::vector<double>{tx, 0.0, tz, q.w, q.x, q.y, q.z};
  };
  double f[2];
  const double kQuarter = std::atan(1.0);
  // square to the face: exactly the former point row t^2 - (h - pad)^2
  std::vector<double> t = grasp(0.0, 0.015, 0.04);
  ASSERT_EQ(grasp_axis(G.O, t.data()), 1);
  grasp_on_face_rows(G.O, pad, t.data(), f, static_cast<double*>(nullptr), kN, 0);
  EXPECT_NEAR(f[0], 0.015 * 0.015 - 0.017 * 0.017, 1e-15);
  EXPECT_NEAR(f[1], 0.04 * 0.04 - 0.052 * 0.052, 1e-15);
  // turned 45 degrees: the pad reaches 8 sqrt(2) = 11.3 mm along x and z
  t = grasp(kQuarter, 0.015, 0.04);
  EXPECT_NEAR(finger_pad_reach(to_matrix(Quatd{t[3], t[4], t[5], t[6]}), 0, pad), pad * std::sqrt(2.0), 1e-15);
  grasp_on_face_rows(G.O, pad, t.data(), f, static_cast<double*>(nullptr), kN, 0);
  EXPECT_GT(f[0], 0) << "10 mm inside the edge, 1.3 mm of the turned pad off the face";
  EXPECT_LT(f[1], 0);
  t = grasp(kQuarter, -0.013, 0.04);
  grasp_on_face_rows(G.O, pad, t.data(), f, static_cast<double*>(nullptr), kN, 0);
  EXPECT_LT(f[0], 0) << "12 mm inside the edge: the turned pad is on the face";
  // the approach axis too: the pad may not hang over the entry face (z = 0.06)
  t = grasp(kQuarter, 0.0, 0.06 - 0.010);
  grasp_on_face_rows(G.O, pad, t.data(), f, static_cast<double*>(nullptr), kN, 0);
  EXPECT_GT(f[1], 0);
  // a pad wider than the face is violated even at the face's middle (d < 0)
  t = grasp(0.0, 0.0, 0.0);
  grasp_on_face_rows(G.O, 0.03, t.data(), f, static_cast<double*>(nullptr), kN, 0);
  EXPECT_GT(f[0], 0);
  // over random turns and positions: f <= 0 exactly when |t_i| + reach_i <= h_i
  PhiloxStream rng(7, 0);
  int checked = 0;
  for (int n = 0; n < 2000; ++n) {
    t = grasp(rng.uniform(-3.2, 3.2), rng.uniform(-0.03, 0.03), rng.uniform(-0.07, 0.07));
    const Mat3d R = to_matrix(Quatd{t[3], t[4], t[5], t[6]});
    grasp_on_face_rows(G.O, pad, t.data(), f, static_cast<double*>(nullptr), kN, 0);
    const int axes[2] = {0, 2};
    for (int r = 0; r < 2; ++r) {
      const int i = axes[r];
      const double margin = G.O.half[i] - std::abs(t[i]) - finger_pad_reach(R, i, pad);
      if (std::abs(margin) < 1e-9) continue;
      EXPECT_EQ(f[r] <= 0, margin > 0) << "turn sample " << n << " axis " << i;
      ++checked;
    }
  }
  EXPECT_GT(checked, 3900);
}

// Float against double: the same code in float rounds at ~6e-8 relative; through the mobile
// FK (a base and 7 joints: ~10 chained rotations, lever arms up to ~1 m) that grows to a few
// 1e-7 relative in values and Jacobian entries (measured: at most 2.3e-7 in values, 2.1e-6 in
// Jacobian entries over these points). The tolerances below (1e-5 values, 2e-5 Jacobian
// entries, relative to 1 + |double|) leave ~10x headroom over that and allow no exceptions: an
// entry can only be off by more where float and double take different branches (nearest
// sphere or pair, face region, grasp axis), which needs two candidates within float rounding
// (~1e-6 m) of each other: a ~1e-4 chance per row at a random point, met by none of these
// points; the old budget (about 1 % of entries) would have hidden a real float-only error.
TEST(MobileRows, FloatAgreesWithDouble) {
  const Arms<double> G;
  const Arms<float> F;
  PhiloxStream rng(76, 0);
  const BoxGeom<double> box = some_box();
  BoxGeom<float> boxf;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) boxf.X_WB.R.m[i][j] = float(box.X_WB.R.m[i][j]);
    boxf.X_WB.p[i] = float(box.X_WB.p[i]);
    boxf.half_size[i] = float(box.half_size[i]);
  }
  for (int trial = 0; trial < 20; ++trial) {
    const auto x = random_x(rng);
    std::vector<float> xf(x.begin(), x.end());
    std::vector<double> fd(30), Jd(30 * kN, 0.0);
    std::vector<float> ff(30), Jf(30 * kN, 0.f);
    panda::Kinematics<double> ka, kb;
    panda::Kinematics<float> kfa, kfb;
    mobile_fk(G.A, x.data() + kRa, x.data() + kQa, ka);
    mobile_fk(G.B, x.data() + kRb, x.data() + kQb, kb);
    mobile_fk(F.A, xf.data() + kRa, xf.data() + kQa, kfa);
    mobile_fk(F.B, xf.data() + kRb, xf.data() + kQb, kfb);
    int r = 0;
    auto both = [&](auto fn_d, auto fn_f, int rows) {
      fn_d(fd.data() + r, Jd.data() + r * kN);
      fn_f(ff.data() + r, Jf.data() + r * kN);
      r += rows;
    };
    both([&](double* f, double* J) { grasp_axis_rows(G.O, x.data() + kT, f, J, kN, kT); },
         [&](float* f, float* J) { grasp_axis_rows(F.O, xf.data() + kT, f, J, kN, kT); }, 2);
    both([&](double* f, double* J) { grasp_palm_clear_row(G.O, G.A, 0.01, x.data() + kT, f, J, kN, kT); },
         [&](float* f, float* J) { grasp_palm_clear_row(F.O, F.A, 0.01f, xf.data() + kT, f, J, kN, kT); }, 1);
    both([&](double* f, double* J) { grasp_on_face_rows(G.O, 0.008, x.data() + kT, f, J, kN, kT); },
         [&](float* f, float* J) { grasp_on_face_rows(F.O, 0.008f, xf.data() + kT, f, J, kN, kT); }, 2);
    both([&](double* f, double* J) { grasp_center_row(G.O, x.data() + kT, f, J, kN, kT); },
         [&](float* f, float* J) { grasp_center_row(F.O, xf.data() + kT, f, J, kN, kT); }, 1);
    both([&](double* f, double* J) { tcp_position_rows(ka, x.data() + kP, Posed::identity(), x.data() + kT, f, J, kN, kRa, kQa, kT, kP); },
         [&](float* f, float* J) { tcp_position_rows(kfa, xf.data() + kP, Pose<float>::identity(), xf.data() + kT, f, J, kN, kRa, kQa, kT, kP); }, 3);
    both([&](double* f, double* J) { tcp_orientation_rows(kb, x.data() + kP, Posed::identity(), x.data() + kT, f, J, kN, kRb, kQb, kT, kP); },
         [&](float* f, float* J) { tcp_orientation_rows(kfb, xf.data() + kP, Pose<float>::identity(), xf.data() + kT, f, J, kN, kRb, kQb, kT, kP); }, 3);
    both([&](double* f, double* J) { arm_box_row(G.A, ka, kAllBodies, 0.05, box, 0.01, f, J, kN, kRa, kQa); },
         [&](float* f, float* J) { arm_box_row(F.A, kfa, kAllBodies, 0.05f, boxf, 0.01f, f, J, kN, kRa, kQa); }, 1);
    both([&](double* f, double* J) { arm_moving_box_row(G.B, kb, kArmOnlyBodies, 0.05, Vec3d{0.1, 0.1, 0.1}, x.data() + kP, 0.01, f, J, kN, kRb, kQb, kP); },
         [&](float* f, float* J) { arm_moving_box_row(F.B, kfb, kArmOnlyBodies, 0.05f, Vec3<float>{0.1f, 0.1f, 0.1f}, xf.data() + kP, 0.01f, f, J, kN, kRb, kQb, kP); }, 1);
    both([&](double* f, double* J) { arm_arm_row(G.A, ka, kAllBodies, 0.05, G.B, kb, kAllBodies, 0.03, 0.01, f, J, kN, kRa, kQa, kRb, kQb); },
         [&](float* f, float* J) { arm_arm_row(F.A, kfa, kAllBodies, 0.05f, F.B, kfb, kAllBodies, 0.03f, 0.01f, f, J, kN, kRa, kQa, kRb, kQb); }, 1);
    both([&](double* f, double* J) { object_box_row(G.O, x.data() + kP, box, 0.01, f, J, kN, kP); },
         [&](float* f, float* J) { object_box_row(F.O, xf.data() + kP, boxf, 0.01f, f, J, kN, kP); }, 1);
    both([&](double* f, double* J) { arm_above_plane_row(G.A, ka, kAbovePlaneBodies, 0.05, 0.02, 0.01, f, J, kN, kRa, kQa); },
         [&](float* f, float* J) { arm_above_plane_row(F.A, kfa, kAbovePlaneBodies, 0.05f, 0.02f, 0.01f, f, J, kN, kRa, kQa); }, 1);
    both([&](double* f, double* J) { arm_self_row(G.A, ka, 0.05, 0.0, f, J, kN, kRa, kQa); },
         [&](float* f, float* J) { arm_self_row(F.A, kfa, 0.05f, 0.0f, f, J, kN, kRa, kQa); }, 1);
    both([&](double* f, double* J) { arm_above_plane_row(G.B, kb, kHandBodies, 0.05, 0.02, 0.0, f, J, kN, kRb, kQb); },
         [&](float* f, float* J) { arm_above_plane_row(F.B, kfb, kHandBodies, 0.05f, 0.02f, 0.0f, f, J, kN, kRb, kQb); }, 1);
    {
      const Posed X_WG{to_matrix(quat_from_yaw(0.6)), {0.05, -0.1, 0.0}};
      const Pose<float> X_WGf = to_float(X_WG);
      const double gh[2] = {0.08, 0.05};
      const float ghf[2] = {0.08f, 0.05f};
      both([&](double* f, double* J) { footprint_in_goal_rows(G.O.half, X_WG, gh, x.data() + kP, f, J, kN, kP); },
           [&](float* f, float* J) { footprint_in_goal_rows(F.O.half, X_WGf, ghf, xf.data() + kP, f, J, kN, kP); }, 4);
    }
    ASSERT_LE(r, 30);
    // the tolerances: see the comment above the test
    for (int i = 0; i < r; ++i) EXPECT_NEAR(ff[i], fd[i], 1e-5 * (1 + std::abs(fd[i]))) << "row " << i;
    int big = 0;
    for (int i = 0; i < r * kN; ++i) big += !(std::abs(Jf[i] - Jd[i]) <= 2e-5 * (1 + std::abs(Jd[i])));
    EXPECT_EQ(big, 0) << big << " Jacobian entries differ";
  }
}
