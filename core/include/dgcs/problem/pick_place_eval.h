// The Pick-and-Place constraint function phi(x; tau) and its exact Jacobian (section 5 and
// Fig. 2b of the paper), written once for host and device: T = double inside Ipopt, float in
// the networks and on the GPU.
//
// Variables x (28 numbers, in this order):
//   p  [0, 7)   placement of the object: position in W, then quat_wxyz (X_WP)
//   t  [7, 14)  the TCP frame in the object frame: position, then quat_wxyz (X_OG)
//   q1 [14, 21) the arm's joints at the pick
//   q2 [21, 28) the arm's joints at the place
// Constraint blocks, in evaluation order (E: equality phi = 0, I: inequality phi <= 0):
//   E p_quat_norm, E t_quat_norm, E place_upright, E place_height, I place_in_goal,
//   E grasp_axis, E grasp_center, I grasp_on_face, I grasp_palm_clear,
//   E pick_position, E pick_orientation, E place_position, E place_orientation,
//   I collision_pick (one row per body and box, or per box), I collision_place (the same),
//   I object_place_clear (one row per obstacle).
// Each block's Jacobian is dense over the variables it touches (its `var_mask`), row-major,
// columns in variable order. docs/constraints.md explains each constraint.
#pragma once

#include "dgcs/math/box_distance.h"
#include "dgcs/problem/block_sinks.h"
#include "dgcs/math/se3.h"
#include "dgcs/problem/mobile_rows.h"
#include "dgcs/robot/panda.h"

namespace dgcs::pick_place {

enum Var { kP = 0, kT = 1, kQ1 = 2, kQ2 = 3, kNumVars = 4 };
// The variables as block_sinks.h describes them: Vars::cols / Vars::col give a block's columns.
using Vars = blocks::VarSizes<7, 7, 7, 7>;
DGCS_HD constexpr int var_size(int v) { return Vars::size(v); }  // every variable has 7 numbers
DGCS_HD constexpr int var_offset(int v) { return Vars::offset(v); }
constexpr int kNumX = Vars::kNumX;
static_assert(kNumX == 28, "28 variables");
constexpr int kMaxObstacles = 16;
constexpr int kMaxObjectSpheres = 64;

enum BlockKind {
  kPQuatNorm, kTQuatNorm, kPlaceUpright, kPlaceHeight, kPlaceInGoal, kGraspAxis, kGraspCenter,
  kGraspOnFace, kGraspPalmClear, kPickPosition, kPickOrientation, kPlacePosition, kPlaceOrientation,
  kCollisionPick, kCollisionPlace, kObjectPlaceClear,
  kCollisionPlaceObject,  // the arm's links at the place against the held object at p
  kSelfCollision,         // index: 0 pick, 1 place
  kHandAbovePlane,        // index: 0 pick, 1 place
  kNumBlockKinds
};

// Box indices of collision blocks: 0 table, 1..n obstacles, n+1 the object at its initial pose.
// Block `index` of a collision block = body * kMaxBoxes + box; body = panda::kNumBodies for a
// row over all bodies (collision_per_box).
constexpr int kMaxBoxes = kMaxObstacles + 2;

// Everything the constraints need of a scene, as plain data (copyable to the device). The arm's
// collision spheres are mobile::ArmGeom's (the tables defined once, for every task): sphere_body,
// sphere_frame, sphere_c, sphere_r, sphere_finger, body_begin; its X_mount is X_W_base.
template <class T>
struct Params : mobile::ArmGeom<T> {
  Pose<T> X_W_base;                 // the arm's link0 (fixed base)
  BoxGeom<T> table;
  int n_obstacles = 0;
  BoxGeom<T> obstacles[kMaxObstacles];
  BoxGeom<T> object_init;           // the object at its initial pose
  Vec3<T> object_half;              // the object's half side lengths
  Pose<T> X_WG;                     // the goal region's frame (centre, on the table top)
  T goal_half[2];                   // the goal region's half side lengths
  T table_top_z;
  T collision_margin;               // required clearance of every collision pair [m]
  T finger_pad_half;                // half side of the modelled finger pad (grasp_on_face) [m]
  T self_collision_margin;          // required clearance between the arm's own spheres [m]
  int collision_per_box = 0;        // 1: one collision row per box (nearest sphere of all bodies)
  int graspable[3];                 // 1 where the object fits between the fingers on that axis
                                    // (= object.graspable: never z when x or y fits)
  mobile::ObjectGeom<T> object;     // its half sides, graspable axes, spheres (for placement)
};

// Which collision pairs exist. Pick: every body against table, obstacles and the object at
// its initial pose, except the hand and fingers against the object (they touch it; the palm is
// kept clear by grasp_palm_clear). Place: every body against table and obstacles. link0 of a
// fixed arm never moves: left out.
DGCS_HD bool collision_pair_pick(int body, int box, int n_obstacles) {
  if (body == panda::kBodyLink0) return false;
  const bool is_object = box == n_obstacles + 1;
  return !(is_object && body >= panda::kBodyHand);
}
DGCS_HD bool collision_pair_place(int body, int box, int n_obstacles) {
  return body != panda::kBodyLink0 && box <= n_obstacles;
}

// The grasp axis: the object axis (among those that fit between the fingers) closest to the
// fingers' closing direction g (the TCP's y axis in the object frame). -1 if none fits.
template <class T>
DGCS_HD int grasp_axis(const Params<T>& P, Vec3<T> g) {
  int best = -1;
  T best_abs = T(-1);
  for (int k = 0; k < 3; ++k) {
    const T a = g[k] < 0 ? -g[k] : g[k];
    if (P.graspable[k] && a > best_abs) { best = k; best_abs = a; }
  }
  return best;
}

// The sphere of index s for a given finger opening, in world (mobile_rows.h's rule).
template <class T>
DGCS_HD Vec3<T> sphere_world(const Params<T>& P, const panda::Kinematics<T>& k, int s, T opening) {
  return mobile::arm_sphere_world<T>(P, k, s, opening);
}

// Vector part of a quaternion product, used by the orientation constraints.
template <class T>
DGCS_HD Vec3<T> vec_of(Quat<T> q) { return {q.x, q.y, q.z}; }
template <class T>
DGCS_HD Quat<T> basis_quat(int k) { return {T(k == 0), T(k == 1), T(k == 2), T(k == 3)}; }

// The orientation error vec(conj(q_a) * conj(q_b) * q_tcp) and its Jacobian. Zero exactly when
// the TCP's rotation equals R(q_b) R(q_a) (either quaternion sign): no spurious solutions.
// Ja: 3 x 4 w.r.t. q_a; Jb: 3 x 4 w.r.t. q_b (nullptr when q_b is a constant); Jq: 3 x 7.
template <class T>
DGCS_HD void orientation_rows(const panda::Kinematics<T>& k, Quat<T> q_a, Quat<T> q_b, T* f, T* Ja, int lda, T* Jb,
                              int ldb, T* Jq, int ldq) {
  const Quat<T> q_tcp = k.quat_W[panda::kTcp];
  const Quat<T> B = conj(q_b) * q_tcp;
  const Quat<T> err = conj(q_a) * B;
  f[0] = err.x; f[1] = err.y; f[2] = err.z;
  for (int c = 0; c < 4; ++c) {
    const Quat<T> d = conj(basis_quat<T>(c)) * B;
    Ja[0 * lda + c] = d.x; Ja[1 * lda + c] = d.y; Ja[2 * lda + c] = d.z;
    if (Jb) {
      const Quat<T> e = conj(q_a) * (conj(basis_quat<T>(c)) * q_tcp);
      Jb[0 * ldb + c] = e.x; Jb[1 * ldb + c] = e.y; Jb[2 * ldb + c] = e.z;
    }
  }
  Vec3<T> w[panda::kMaxDof];
  rotation_jacobian(k, panda::kTcp, w);
  for (int d = 0; d < panda::kArmDof; ++d) {
    const Vec3<T> wd = w[k.n_base + d];
    const Quat<T> dq = Quat<T>{0, wd.x / 2, wd.y / 2, wd.z / 2} * q_tcp;
    const Quat<T> e = conj(q_a) * (conj(q_b) * dq);
    Jq[0 * ldq + d] = e.x; Jq[1 * ldq + d] = e.y; Jq[2 * ldq + d] = e.z;
  }
}

// Evaluates every block in order. The sink decides where values go:
//   T* Sink::begin(int kind, int index, int rows, int var_mask, T*& J)
// returns the block's f (rows values) and sets J (rows x Vars::cols(var_mask), zeroed);
// a sink may return J = nullptr to skip Jacobians, or f = nullptr to skip the block (nothing of
// it is computed: block_sinks.h).
template <class T, class Sink>
DGCS_HD void evaluate(const Params<T>& P, const T* x, Sink& sink) {
  const T* xp = x + var_offset(kP);
  const T* xt = x + var_offset(kT);
  const T* xq1 = x + var_offset(kQ1);
  const T* xq2 = x + var_offset(kQ2);
  const Vec3<T> pos_p{xp[0], xp[1], xp[2]};
  const Quat<T> q_p{xp[3], xp[4], xp[5], xp[6]};
  const Vec3<T> pos_t{xt[0], xt[1], xt[2]};
  const Quat<T> q_t{xt[3], xt[4], xt[5], xt[6]};
  const Mat3<T> R_p = to_matrix(q_p);
  const Mat3<T> R_t = to_matrix(q_t);
  T* J;
  T* f;
  const int mP = 1 << kP, mT = 1 << kT, mQ1 = 1 << kQ1, mQ2 = 1 << kQ2;
  const auto lanes = blocks::lanes_of(sink);  // the collision rows' searches (block_lanes.h)

  // --- unit quaternions
  if ((f = sink.begin(kPQuatNorm, 0, 1, mP, J))) {
    f[0] = norm2(q_p) - 1;
    if (J) for (int c = 0; c < 4; ++c) J[3 + c] = 2 * xp[3 + c];
  }
  if ((f = sink.begin(kTQuatNorm, 0, 1, mT, J))) {
    f[0] = norm2(q_t) - 1;
    if (J) for (int c = 0; c < 4; ++c) J[3 + c] = 2 * xt[3 + c];
  }

  // --- placement: resting on the table (a face down, z axis vertical), inside the goal region
  {
    if ((f = sink.begin(kPlaceUpright, 0, 2, mP, J))) {
      Vec3<T> dz[4];
      rotate_derivative(q_p, Vec3<T>{0, 0, 1}, dz);
      f[0] = R_p.m[0][2];
      f[1] = R_p.m[1][2];
      if (J) for (int c = 0; c < 4; ++c) { J[3 + c] = dz[c].x; J[7 + 3 + c] = dz[c].y; }
    }
    if ((f = sink.begin(kPlaceHeight, 0, 1, mP, J))) {
      f[0] = pos_p.z - P.table_top_z - P.object_half.z;
      if (J) J[2] = 1;
    }
    // the whole footprint (its 4 corners) inside the goal rectangle
    if ((f = sink.begin(kPlaceInGoal, 0, 4, mP, J)))
      mobile::footprint_in_goal_rows(P.object_half, P.X_WG, P.goal_half, xp, f, J, 7, 0);
  }

  // --- grasp: fingers on a pair of opposite faces, closing along an object axis
  const Vec3<T> g = R_t.col(1);
  int ka = grasp_axis(P, g);
  if (ka < 0) ka = 0;  // no axis fits: the problem builder refuses such scenes
  const int ki = ka == 0 ? 1 : 0, kj = ka == 2 ? 1 : 2;
  const T opening = 2 * P.object_half[ka];
  {
    if ((f = sink.begin(kGraspAxis, 0, 2, mT, J))) {
      Vec3<T> dg[4];
      rotate_derivative(q_t, Vec3<T>{0, 1, 0}, dg);
      f[0] = g[ki];
      f[1] = g[kj];
      if (J) for (int c = 0; c < 4; ++c) { J[3 + c] = dg[c][ki]; J[7 + 3 + c] = dg[c][kj]; }
    }
    if ((f = sink.begin(kGraspCenter, 0, 1, mT, J))) {
      f[0] = pos_t[ka];
      if (J) J[ka] = 1;
    }
    // the whole finger pad inside the faces (mobile_rows.h)
    if ((f = sink.begin(kGraspOnFace, 0, 2, mT, J)))
      mobile::grasp_on_face_rows(P.object, P.finger_pad_half, xt, f, J, 7, 0);
    // the palm's spheres, in the object frame, against the object
    if ((f = sink.begin(kGraspPalmClear, 0, 1, mT, J))) {
      BoxGeom<T> obj{Pose<T>::identity(), P.object_half};
      T dmin = T(1e30);
      Vec3<T> gmin{0, 0, 0}, cG_min{0, 0, 0};
      for (int s = P.body_begin[panda::kBodyHand]; s < P.body_begin[panda::kBodyHand + 1]; ++s) {
        const Vec3<T> cG{P.sphere_c[s].x, P.sphere_c[s].y, P.sphere_c[s].z - T(panda::kTcpOffset)};
        const Vec3<T> cO = R_t * cG + pos_t;
        Vec3<T> gr;
        const T d = point_box_distance(obj, cO, gr) - P.sphere_r[s];
        if (d < dmin) { dmin = d; gmin = gr; cG_min = cG; }
      }
      f[0] = P.collision_margin - dmin;
      if (J) {
        Vec3<T> dc[4];
        rotate_derivative(q_t, cG_min, dc);
        for (int c = 0; c < 3; ++c) J[c] = -gmin[c];
        for (int c = 0; c < 4; ++c) J[3 + c] = -dot(gmin, dc[c]);
      }
    }
  }

  // --- kinematics: the TCP at pick and place agrees with the object through t
  panda::Kinematics<T> k1, k2;
  forward_kinematics(xq1, static_cast<const T*>(nullptr), P.X_W_base, k1);
  forward_kinematics(xq2, static_cast<const T*>(nullptr), P.X_W_base, k2);
  const Pose<T>& X_WO = P.object_init.X_WB;
  const Quat<T> q_WO = to_quat(X_WO.R);
  {
    const Vec3<T> tcp1 = k1.X_W[panda::kTcp].p;
    if ((f = sink.begin(kPickPosition, 0, 3, mT | mQ1, J))) {
      const Vec3<T> target = X_WO * pos_t;
      for (int r = 0; r < 3; ++r) f[r] = tcp1[r] - target[r];
      if (J) {
        const int ld = Vars::cols(mT | mQ1), cq = Vars::col(mT | mQ1, kQ1);
        Vec3<T> cols[panda::kMaxDof];
        point_jacobian(k1, panda::kTcp, tcp1, cols);
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) J[r * ld + c] = -X_WO.R.m[r][c];
          for (int d = 0; d < 7; ++d) J[r * ld + cq + d] = cols[d][r];
        }
      }
    }
    if ((f = sink.begin(kPickOrientation, 0, 3, mT | mQ1, J))) {
      if (J) {
        const int ld = Vars::cols(mT | mQ1);
        orientation_rows(k1, q_t, q_WO, f, J + 3, ld, static_cast<T*>(nullptr), 0, J + Vars::col(mT | mQ1, kQ1), ld);
      } else {
        T Ja[12], Jq[21];
        orientation_rows(k1, q_t, q_WO, f, Ja, 4, static_cast<T*>(nullptr), 0, Jq, 7);
      }
    }
  }
  {
    const Vec3<T> tcp2 = k2.X_W[panda::kTcp].p;
    const int m = mP | mT | mQ2;
    if ((f = sink.begin(kPlacePosition, 0, 3, m, J))) {
      const Vec3<T> target = R_p * pos_t + pos_p;
      for (int r = 0; r < 3; ++r) f[r] = tcp2[r] - target[r];
      if (J) {
        const int ld = Vars::cols(m), ct = Vars::col(m, kT), cq = Vars::col(m, kQ2);
        Vec3<T> dpt[4], cols[panda::kMaxDof];
        rotate_derivative(q_p, pos_t, dpt);
        point_jacobian(k2, panda::kTcp, tcp2, cols);
        for (int r = 0; r < 3; ++r) {
          J[r * ld + r] = -1;
          for (int c = 0; c < 4; ++c) J[r * ld + 3 + c] = -dpt[c][r];
          for (int c = 0; c < 3; ++c) J[r * ld + ct + c] = -R_p.m[r][c];
          for (int d = 0; d < 7; ++d) J[r * ld + cq + d] = cols[d][r];
        }
      }
    }
    if ((f = sink.begin(kPlaceOrientation, 0, 3, m, J))) {
      if (J) {
        const int ld = Vars::cols(m);
        orientation_rows(k2, q_t, q_p, f, J + Vars::col(m, kT) + 3, ld, J + 3, ld, J + Vars::col(m, kQ2), ld);
      } else {
        T Ja[12], Jb[12], Jq[21];
        orientation_rows(k2, q_t, q_p, f, Ja, 4, Jb, 4, Jq, 7);
      }
    }
  }

  // --- collision avoidance with a margin: one row per (body, box) pair, or with
  // collision_per_box one row per box (the nearest sphere of all bodies that may touch it)
  for (int c = 0; c < 2; ++c) {
    const panda::Kinematics<T>& k = c == 0 ? k1 : k2;
    const int kind = c == 0 ? kCollisionPick : kCollisionPlace;
    const int mask = c == 0 ? mQ1 : mQ2;
    const int n_boxes = c == 0 ? P.n_obstacles + 2 : P.n_obstacles + 1;
    for (int box = 0; box < n_boxes; ++box) {
      const BoxGeom<T>& b = box == 0 ? P.table : (box <= P.n_obstacles ? P.obstacles[box - 1] : P.object_init);
      auto pair = [&](int body) {
        return c == 0 ? collision_pair_pick(body, box, P.n_obstacles) : collision_pair_place(body, box, P.n_obstacles);
      };
      if (P.collision_per_box) {
        if (!(f = sink.begin(kind, panda::kNumBodies * kMaxBoxes + box, 1, mask, J))) continue;
        int bodies = 0;  // the nearest sphere of all bodies that pair with this box
        for (int body = 0; body < panda::kNumBodies; ++body)
          if (pair(body)) bodies |= 1 << body;
        mobile::arm_box_row<T>(P, k, bodies, opening, b, P.collision_margin, f, J, 7, -1, 0, lanes);
        continue;
      }
      for (int body = 0; body < panda::kNumBodies; ++body)
        if (pair(body) && (f = sink.begin(kind, body * kMaxBoxes + box, 1, mask, J)))
          mobile::arm_box_row<T>(P, k, 1 << body, opening, b, P.collision_margin, f, J, 7, -1, 0, lanes);
    }
  }
  // the placed object against the obstacles (it rests on the table: no table row): its nearest
  // sphere or corner (mobile::object_box_row)
  for (int o = 0; o < P.n_obstacles; ++o) {
    if ((f = sink.begin(kObjectPlaceClear, o, 1, mP, J)))
      mobile::object_box_row(P.object, xp, P.obstacles[o], P.collision_margin, f, J, 7, 0, lanes);
  }
  // the arm's links (not hand and fingers, which hold it) at the place against the held object
  {
    const int m = mP | mQ2;
    if ((f = sink.begin(kCollisionPlaceObject, 0, 1, m, J)))
      mobile::arm_moving_box_row<T>(P, k2, mobile::kArmOnlyBodies, opening, P.object_half, xp, P.collision_margin, f, J,
                                    Vars::cols(m), -1, Vars::col(m, kQ2), Vars::col(m, kP), lanes);
  }
  // each configuration against itself, and its hand and fingers above the table top's plane
  for (int c = 0; c < 2; ++c) {
    if ((f = sink.begin(kSelfCollision, c, 1, c == 0 ? mQ1 : mQ2, J)))
      mobile::arm_self_row<T>(P, c == 0 ? k1 : k2, opening, P.self_collision_margin, f, J, 7, -1, 0, lanes);
  }
  for (int c = 0; c < 2; ++c) {
    if ((f = sink.begin(kHandAbovePlane, c, 1, c == 0 ? mQ1 : mQ2, J)))
      mobile::arm_above_plane_row<T>(P, c == 0 ? k1 : k2, mobile::kHandBodies, opening, P.table_top_z, T(0), f, J, 7,
                                     -1, 0, lanes);
  }
}

// The sink that writes f and J of every block consecutively (block_sinks.h).
template <class T>
using ArraySink = blocks::ArraySink<T, Vars>;

// The task's evaluation description (block_sinks.h): what TaskProblem and the kernels use.
struct Eval {
  using Vars = pick_place::Vars;
  template <class T>
  using Params = pick_place::Params<T>;
  template <class T, class Sink>
  DGCS_HD static void evaluate(const Params<T>& P, const T* x, Sink& sink) {
    pick_place::evaluate(P, x, sink);
  }
};

}  // namespace dgcs::pick_place
