// The Assembly constraint function phi(x; tau) and its exact Jacobian (section 6.2 and Fig. 5 of
// the paper): two mobile Pandas A and B each pick one box (A object 1, the T's bar; B object 2,
// the T's stem) and hold them, in the air, assembled into a T. Written once for host and device:
// T = double inside Ipopt, float in the networks and on the GPU. docs/assembly.md explains it.
//
// Variables x (62 numbers, in this order):
//   p_1  [0, 7)    X_W1: object 1 at the assembly (position, quat_wxyz)
//   p_2  [7, 14)   X_W2: object 2 at the assembly
//   r_a  [14, 17)  robot A's base (x, y, yaw)
//   r_b  [17, 20)  robot B's base
//   t_a  [20, 27)  X_1Ga: A's TCP in object 1's frame (the grasp)
//   t_b  [27, 34)  X_2Gb: B's TCP in object 2's frame
//   q_a1 [34, 41)  A's joints at its pick       q_b1 [41, 48)  B's joints at its pick
//   q_a2 [48, 55)  A's joints at the assembly   q_b2 [55, 62)  B's joints at the assembly
//
// The T (the assembly manifold, predefined faces): object 2's -x end face lies on object 1's +y
// side face, object 2's x axis along object 1's +y (the face normal), rotation about it free:
//   E assembly_axis       (2)  a = R_1^T R_2 e_x: a_x = 0, a_z = 0
//   I assembly_axis_sign  (1)  -a_y <= 0 (with the two equalities: a = +e_y; the sign is an
//                              inequality so that the Jacobian keeps full rank)
//   E assembly_contact    (1)  u = R_1^T (p_2 + R_2 (-h2x, 0, 0) - p_1), the centre of object 2's
//                              end face in object 1's frame: u_y - h1y = 0 (on the face plane)
//   I assembly_on_face    (4)  +-u_x - contact_half_x <= 0, +-u_z - contact_half_z <= 0: the stem's
//                              axis pierces the middle part of the face (stable contact)
//   I assembly_height     (2)  height_min - (p_1z - top) <= 0, (p_1z - top) - height_max <= 0
// The rest (E: equality phi = 0, I: inequality phi <= 0), in evaluation order:
//   E quat_norm[p_1, p_2, t_a, t_b], the T rows above,
//   E grasp_axis[a,b] (2), E grasp_center[a,b] (1), I grasp_on_face[a,b] (2), I grasp_palm_clear[a,b] (1),
//   E pick_position[a,b], E pick_orientation[a,b]: TCP at X_Wk_init * t (3 + 3),
//   E hold_position[a,b], E hold_orientation[a,b]: TCP at p_k * t at the assembly (3 + 3),
//   I collision_pick[arm,box]: per box, the nearest sphere of the bodies that may touch it
//     (boxes: table, obstacles, object 1 and object 2 at their initial poses; the arm's links only
//     against its own object, all its bodies against the other one),
//   I collision_assembly[arm,box]: table and obstacles (fixed), object 1 at p_1 and object 2 at p_2
//     (moving; again links only against the arm's own object),
//   I collision_arms: A against B at the assembly, all bodies,
//   I object_clear[object,box]: each object at the assembly against the table and the obstacles
//     (its nearest sphere or corner: mobile::object_box_row),
//   I base_table[arm]: the base's disc outside the table, I base_base: the two discs apart,
//   I arm_above_base_plane[arm,pick|assembly]: the lowest sphere of link2..link7 above the table
//     top's plane (the bases' top), so that no arm reaches into its own base or the floor.
// Each block's Jacobian is dense over the variables it touches (its var_mask), row-major, columns
// in variable order. The shared rows (grasps, kinematics, collisions, bases) are mobile_rows.h's.
#pragma once

#include "dgcs/math/box_distance.h"
#include "dgcs/problem/block_sinks.h"
#include "dgcs/math/se3.h"
#include "dgcs/problem/mobile_rows.h"
#include "dgcs/robot/panda.h"

namespace dgcs::assembly {

enum Var { kP1 = 0, kP2, kRA, kRB, kTA, kTB, kQA1, kQB1, kQA2, kQB2, kNumVars };
// The variables as block_sinks.h describes them: Vars::cols / Vars::col give a block's columns.
using Vars = blocks::VarSizes<7, 7, 3, 3, 7, 7, 7, 7, 7, 7>;
DGCS_HD constexpr int var_size(int v) { return Vars::size(v); }
DGCS_HD constexpr int var_offset(int v) { return Vars::offset(v); }
constexpr int kNumX = 62;
static_assert(var_offset(kNumVars) == kNumX, "the variables add up to 62 numbers");
constexpr int kMaxObstacles = 16;
// Box indices of the collision blocks: 0 table, 1..n obstacles, n + 1 object 1, n + 2 object 2.
// Block index = arm * kMaxBoxes + box (arm 0 = A, 1 = B); object_clear: object * kMaxBoxes + box.
constexpr int kMaxBoxes = kMaxObstacles + 3;

enum BlockKind {
  kQuatNorm,          // index 0 p_1, 1 p_2, 2 t_a, 3 t_b
  kAssemblyAxis, kAssemblyAxisSign, kAssemblyContact, kAssemblyOnFace, kAssemblyHeight,
  kGraspAxis, kGraspCenter, kGraspOnFace, kGraspPalmClear,            // index: arm
  kPickPosition, kPickOrientation, kHoldPosition, kHoldOrientation,   // index: arm
  kCollisionPick, kCollisionAssembly,                                 // index: arm * kMaxBoxes + box
  kCollisionArms,
  kObjectClear,                                                       // index: object * kMaxBoxes + box
  kBaseTable,                                                         // index: arm
  kBaseBase,
  kArmAboveBasePlane,                                                 // index: arm * 2 + (0 pick, 1 assembly)
  kSelfCollision, kHandAbovePlane,                                    // index: arm * 2 + (0 pick, 1 assembly)
  kCollisionArmsPick,                                                 // A against B at the picks
  kNumBlockKinds
};

// Everything the constraints need of a scene, as plain data (copyable to the device).
template <class T>
struct Params {
  mobile::ArmGeom<T> arm[2];          // A, B
  mobile::ObjectGeom<T> object[2];    // object 1 (A's, the bar), object 2 (B's, the stem)
  BoxGeom<T> object_init[2];          // the objects at their initial poses
  BoxGeom<T> table;
  int n_obstacles = 0;
  BoxGeom<T> obstacles[kMaxObstacles];
  T table_top_z;
  T collision_margin;                 // required clearance of every collision pair [m]
  T finger_pad_half;                  // half side of the modelled finger pad (grasp_on_face) [m]
  T self_collision_margin;            // between an arm's own spheres [m]
  T contact_half_x, contact_half_z;   // where object 2's axis may pierce object 1's +y face [m]
  T height_min, height_max;           // object 1's centre above the table top at the assembly [m]
  T base_radius;                      // the bases' footprint discs [m]
};


// ---- the T rows (assembly-specific; p1, p2: the 7 values of each pose) ----------------------
// E 2 rows: a_x, a_z of a = R_1^T R_2 e_x (object 2's x axis in object 1's frame).
template <class T>
DGCS_HD void assembly_axis_rows(const T* p1, const T* p2, T* f, T* J, int ld, int c_p1, int c_p2) {
  const Quat<T> q1{p1[3], p1[4], p1[5], p1[6]}, q2{p2[3], p2[4], p2[5], p2[6]};
  const Mat3<T> R1 = to_matrix(q1), R2 = to_matrix(q2);
  const Vec3<T> x2 = R2.col(0);
  const int axes[2] = {0, 2};
  Vec3<T> dx2[4];
  if (J) rotate_derivative(q2, Vec3<T>{1, 0, 0}, dx2);
  for (int r = 0; r < 2; ++r) {
    const int i = axes[r];
    f[r] = dot(R1.col(i), x2);
    if (!J) continue;
    Vec3<T> de[4];
    rotate_derivative(q1, Vec3<T>{T(i == 0), T(i == 1), T(i == 2)}, de);
    for (int c = 0; c < 4; ++c) {
      J[r * ld + c_p1 + 3 + c] = dot(de[c], x2);
      J[r * ld + c_p2 + 3 + c] = dot(R1.col(i), dx2[c]);
    }
  }
}

// I 1 row: -a_y (object 2's x axis points out of object 1's +y face, not into it).
template <class T>
DGCS_HD void assembly_axis_sign_row(const T* p1, const T* p2, T* f, T* J, int ld, int c_p1, int c_p2) {
  const Quat<T> q1{p1[3], p1[4], p1[5], p1[6]}, q2{p2[3], p2[4], p2[5], p2[6]};
  const Vec3<T> y1 = to_matrix(q1).col(1), x2 = to_matrix(q2).col(0);
  f[0] = -dot(y1, x2);
  (void)ld;  // one row
  if (!J) return;
  Vec3<T> dy1[4], dx2[4];
  rotate_derivative(q1, Vec3<T>{0, 1, 0}, dy1);
  rotate_derivative(q2, Vec3<T>{1, 0, 0}, dx2);
  for (int c = 0; c < 4; ++c) {
    J[c_p1 + 3 + c] = -dot(dy1[c], x2);
    J[c_p2 + 3 + c] = -dot(y1, dx2[c]);
  }
}

// u = R_1^T (p_2 + R_2 (-h2x, 0, 0) - p_1): the centre of object 2's -x end face in object 1's
// frame, and its derivatives (du_i / d(p_1, p_2) as 7 + 7 values per component).
template <class T>
struct FaceCentre {
  Vec3<T> u;
  T d1[3][7], d2[3][7];
};
template <class T>
DGCS_HD FaceCentre<T> face_centre(const T* p1, const T* p2, T h2x, bool derivatives) {
  const Quat<T> q1{p1[3], p1[4], p1[5], p1[6]}, q2{p2[3], p2[4], p2[5], p2[6]};
  const Mat3<T> R1 = to_matrix(q1), R2 = to_matrix(q2);
  const Vec3<T> e{-h2x, T(0), T(0)};
  const Vec3<T> w = Vec3<T>{p2[0], p2[1], p2[2]} + R2 * e - Vec3<T>{p1[0], p1[1], p1[2]};
  FaceCentre<T> F;
  F.u = mul_transpose(R1, w);
  if (!derivatives) return F;
  Vec3<T> dR2e[4];
  rotate_derivative(q2, e, dR2e);
  for (int i = 0; i < 3; ++i) {
    const Vec3<T> ei = R1.col(i);
    Vec3<T> de[4];
    rotate_derivative(q1, Vec3<T>{T(i == 0), T(i == 1), T(i == 2)}, de);
    for (int c = 0; c < 3; ++c) {
      F.d1[i][c] = -ei[c];
      F.d2[i][c] = ei[c];
    }
    for (int c = 0; c < 4; ++c) {
      F.d1[i][3 + c] = dot(de[c], w);
      F.d2[i][3 + c] = dot(ei, dR2e[c]);
    }
  }
  return F;
}

// E 1 row: u_y - h1y (the end face's centre on object 1's +y face plane).
template <class T>
DGCS_HD void assembly_contact_row(const Params<T>& P, const T* p1, const T* p2, T* f, T* J, int ld, int c_p1,
                                  int c_p2) {
  const FaceCentre<T> F = face_centre(p1, p2, P.object[1].half.x, J != nullptr);
  f[0] = F.u.y - P.object[0].half.y;
  (void)ld;  // one row
  if (!J) return;
  for (int c = 0; c < 7; ++c) {
    J[c_p1 + c] = F.d1[1][c];
    J[c_p2 + c] = F.d2[1][c];
  }
}

// I 4 rows: u_x - lx, -u_x - lx, u_z - lz, -u_z - lz (inside the middle part of the face).
template <class T>
DGCS_HD void assembly_on_face_rows(const Params<T>& P, const T* p1, const T* p2, T* f, T* J, int ld, int c_p1,
                                   int c_p2) {
  const FaceCentre<T> F = face_centre(p1, p2, P.object[1].half.x, J != nullptr);
  const int comp[4] = {0, 0, 2, 2};
  const T sign[4] = {1, -1, 1, -1};
  const T lim[4] = {P.contact_half_x, P.contact_half_x, P.contact_half_z, P.contact_half_z};
  for (int r = 0; r < 4; ++r) {
    f[r] = sign[r] * F.u[comp[r]] - lim[r];
    if (!J) continue;
    for (int c = 0; c < 7; ++c) {
      J[r * ld + c_p1 + c] = sign[r] * F.d1[comp[r]][c];
      J[r * ld + c_p2 + c] = sign[r] * F.d2[comp[r]][c];
    }
  }
}

// I 2 rows: object 1's centre between height_min and height_max above the table top.
template <class T>
DGCS_HD void assembly_height_rows(const Params<T>& P, const T* p1, T* f, T* J, int ld, int c_p1) {
  const T h = p1[2] - P.table_top_z;
  f[0] = P.height_min - h;
  f[1] = h - P.height_max;
  if (J) {
    J[c_p1 + 2] = -1;
    J[ld + c_p1 + 2] = 1;
  }
}

// The finger opening of a grasp: the object's width along the grasp axis.
template <class T>
DGCS_HD T grasp_opening(const mobile::ObjectGeom<T>& O, const T* t) {
  return 2 * O.half[mobile::grasp_axis(O, t)];
}

// Evaluates every block in order. The sink decides where values go:
//   T* Sink::begin(int kind, int index, int rows, int var_mask, T*& J)
// returns the block's f (rows values) and sets J (rows x Vars::cols(var_mask), zeroed);
// a sink may return J = nullptr to skip Jacobians, or f = nullptr to skip the block (nothing of
// it is computed: block_sinks.h).
template <class T, class Sink>
DGCS_HD void evaluate(const Params<T>& P, const T* x, Sink& sink) {
  const T* xp[2] = {x + var_offset(kP1), x + var_offset(kP2)};
  const T* xr[2] = {x + var_offset(kRA), x + var_offset(kRB)};
  const T* xt[2] = {x + var_offset(kTA), x + var_offset(kTB)};
  const T* xq1[2] = {x + var_offset(kQA1), x + var_offset(kQB1)};
  const T* xq2[2] = {x + var_offset(kQA2), x + var_offset(kQB2)};
  const int vp[2] = {kP1, kP2}, vr[2] = {kRA, kRB}, vt[2] = {kTA, kTB}, vq1[2] = {kQA1, kQB1},
            vq2[2] = {kQA2, kQB2};
  T* J;
  T* f;
  const auto lanes = blocks::lanes_of(sink);  // the collision rows' searches (block_lanes.h)

  // --- unit quaternions: p_1, p_2, t_a, t_b
  {
    const T* xs[4] = {xp[0], xp[1], xt[0], xt[1]};
    const int vs[4] = {kP1, kP2, kTA, kTB};
    for (int i = 0; i < 4; ++i) {
      if (!(f = sink.begin(kQuatNorm, i, 1, 1 << vs[i], J))) continue;
      const T* v = xs[i];
      f[0] = v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6] - 1;
      if (J) for (int c = 0; c < 4; ++c) J[3 + c] = 2 * v[3 + c];
    }
  }

  // --- the T: object 2's -x end face on object 1's +y face, perpendicular
  {
    const int m = (1 << kP1) | (1 << kP2);
    const int ld = Vars::cols(m), c1 = Vars::col(m, kP1), c2 = Vars::col(m, kP2);
    if ((f = sink.begin(kAssemblyAxis, 0, 2, m, J)))
      assembly_axis_rows(xp[0], xp[1], f, J, ld, c1, c2);
    if ((f = sink.begin(kAssemblyAxisSign, 0, 1, m, J)))
      assembly_axis_sign_row(xp[0], xp[1], f, J, ld, c1, c2);
    if ((f = sink.begin(kAssemblyContact, 0, 1, m, J)))
      assembly_contact_row(P, xp[0], xp[1], f, J, ld, c1, c2);
    if ((f = sink.begin(kAssemblyOnFace, 0, 4, m, J)))
      assembly_on_face_rows(P, xp[0], xp[1], f, J, ld, c1, c2);
    if ((f = sink.begin(kAssemblyHeight, 0, 2, 1 << kP1, J)))
      assembly_height_rows(P, xp[0], f, J, 7, 0);
  }

  // --- grasps: A's on object 1, B's on object 2
  for (int a = 0; a < 2; ++a) {
    const int m = 1 << vt[a];
    const mobile::ObjectGeom<T>& O = P.object[a];
    if ((f = sink.begin(kGraspAxis, a, 2, m, J)))
      mobile::grasp_axis_rows(O, xt[a], f, J, 7, 0);
    if ((f = sink.begin(kGraspCenter, a, 1, m, J)))
      mobile::grasp_center_row(O, xt[a], f, J, 7, 0);
    if ((f = sink.begin(kGraspOnFace, a, 2, m, J)))
      mobile::grasp_on_face_rows(O, P.finger_pad_half, xt[a], f, J, 7, 0);
    if ((f = sink.begin(kGraspPalmClear, a, 1, m, J)))
      mobile::grasp_palm_clear_row(O, P.arm[a], P.collision_margin, xt[a], f, J, 7, 0);
  }

  // --- kinematics: each arm at its pick and at the assembly
  panda::Kinematics<T> k1[2], k2[2];
  T opening[2];
  for (int a = 0; a < 2; ++a) {
    mobile::mobile_fk(P.arm[a], xr[a], xq1[a], k1[a]);
    mobile::mobile_fk(P.arm[a], xr[a], xq2[a], k2[a]);
    opening[a] = grasp_opening(P.object[a], xt[a]);
  }
  for (int a = 0; a < 2; ++a) {
    const int m = (1 << vr[a]) | (1 << vt[a]) | (1 << vq1[a]);
    const int ld = Vars::cols(m), cr = Vars::col(m, vr[a]), ct = Vars::col(m, vt[a]), cq = Vars::col(m, vq1[a]);
    if ((f = sink.begin(kPickPosition, a, 3, m, J)))
      mobile::tcp_position_rows(k1[a], static_cast<const T*>(nullptr), P.object_init[a].X_WB, xt[a], f, J, ld, cr, cq,
                                ct, -1);
    if ((f = sink.begin(kPickOrientation, a, 3, m, J)))
      mobile::tcp_orientation_rows(k1[a], static_cast<const T*>(nullptr), P.object_init[a].X_WB, xt[a], f, J, ld, cr,
                                   cq, ct, -1);
  }
  for (int a = 0; a < 2; ++a) {
    const int m = (1 << vp[a]) | (1 << vr[a]) | (1 << vt[a]) | (1 << vq2[a]);
    const int ld = Vars::cols(m), cp = Vars::col(m, vp[a]), cr = Vars::col(m, vr[a]), ct = Vars::col(m, vt[a]),
              cq = Vars::col(m, vq2[a]);
    if ((f = sink.begin(kHoldPosition, a, 3, m, J)))
      mobile::tcp_position_rows(k2[a], xp[a], P.object_init[a].X_WB, xt[a], f, J, ld, cr, cq, ct, cp);
    if ((f = sink.begin(kHoldOrientation, a, 3, m, J)))
      mobile::tcp_orientation_rows(k2[a], xp[a], P.object_init[a].X_WB, xt[a], f, J, ld, cr, cq, ct, cp);
  }

  // --- collisions at the picks: table, obstacles (all bodies), the initial objects (the arm's
  // links only against its own object: its hand and fingers hold it; all bodies against the other)
  const int n_box = P.n_obstacles + 1;
  for (int a = 0; a < 2; ++a) {
    const int m = (1 << vr[a]) | (1 << vq1[a]);
    const int ld = Vars::cols(m), cr = Vars::col(m, vr[a]), cq = Vars::col(m, vq1[a]);
    for (int box = 0; box < n_box + 2; ++box) {
      const int obj = box - n_box;  // 0 object 1, 1 object 2, < 0 table or obstacle
      const BoxGeom<T>& b = box == 0 ? P.table : (obj < 0 ? P.obstacles[box - 1] : P.object_init[obj]);
      const int mask = obj == a ? mobile::kArmOnlyBodies : mobile::kAllBodies;
      if ((f = sink.begin(kCollisionPick, a * kMaxBoxes + box, 1, m, J)))
        mobile::arm_box_row(P.arm[a], k1[a], mask, opening[a], b, P.collision_margin, f, J, ld, cr, cq, lanes);
    }
  }
  // --- collisions at the assembly: table, obstacles, the two objects where they are held
  for (int a = 0; a < 2; ++a) {
    const int m = (1 << vr[a]) | (1 << vq2[a]);
    const int ld = Vars::cols(m), cr = Vars::col(m, vr[a]), cq = Vars::col(m, vq2[a]);
    for (int box = 0; box < n_box; ++box) {
      const BoxGeom<T>& b = box == 0 ? P.table : P.obstacles[box - 1];
      if ((f = sink.begin(kCollisionAssembly, a * kMaxBoxes + box, 1, m, J)))
        mobile::arm_box_row(P.arm[a], k2[a], mobile::kAllBodies, opening[a], b, P.collision_margin, f, J, ld, cr, cq,
                            lanes);
    }
    for (int obj = 0; obj < 2; ++obj) {
      const int mo = m | (1 << vp[obj]);
      const int ldo = Vars::cols(mo);
      const int mask = obj == a ? mobile::kArmOnlyBodies : mobile::kAllBodies;
      if ((f = sink.begin(kCollisionAssembly, a * kMaxBoxes + n_box + obj, 1, mo, J)))
        mobile::arm_moving_box_row(P.arm[a], k2[a], mask, opening[a], P.object[obj].half, xp[obj], P.collision_margin, f,
                                   J, ldo, Vars::col(mo, vr[a]), Vars::col(mo, vq2[a]), Vars::col(mo, vp[obj]), lanes);
    }
  }
  {
    const int m = (1 << kRA) | (1 << kRB) | (1 << kQA2) | (1 << kQB2);
    if ((f = sink.begin(kCollisionArms, 0, 1, m, J)))
      mobile::arm_arm_row(P.arm[0], k2[0], mobile::kAllBodies, opening[0], P.arm[1], k2[1], mobile::kAllBodies,
                          opening[1], P.collision_margin, f, J, Vars::cols(m), Vars::col(m, kRA), Vars::col(m, kQA2),
                          Vars::col(m, kRB), Vars::col(m, kQB2), lanes);
  }
  // --- the held objects against the table and the obstacles
  for (int obj = 0; obj < 2; ++obj)
    for (int box = 0; box < n_box; ++box) {
      const BoxGeom<T>& b = box == 0 ? P.table : P.obstacles[box - 1];
      if ((f = sink.begin(kObjectClear, obj * kMaxBoxes + box, 1, 1 << vp[obj], J)))
        mobile::object_box_row(P.object[obj], xp[obj], b, P.collision_margin, f, J, 7, 0, lanes);
    }
  // --- the bases: outside the table, apart from each other
  for (int a = 0; a < 2; ++a) {
    if ((f = sink.begin(kBaseTable, a, 1, 1 << vr[a], J)))
      mobile::base_box_row(xr[a], P.base_radius, P.table, P.collision_margin, f, J, 3, 0);
  }
  {
    const int m = (1 << kRA) | (1 << kRB);
    if ((f = sink.begin(kBaseBase, 0, 1, m, J)))
      mobile::base_base_row(xr[0], xr[1], P.base_radius, P.collision_margin, f, J, Vars::cols(m), Vars::col(m, kRA),
                            Vars::col(m, kRB));
  }
  // --- every configuration's links 2-7 above the table top's plane (out of its own base, the floor)
  for (int a = 0; a < 2; ++a)
    for (int c = 0; c < 2; ++c) {
      const int vq = c == 0 ? vq1[a] : vq2[a];
      const int m = (1 << vr[a]) | (1 << vq);
      if ((f = sink.begin(kArmAboveBasePlane, a * 2 + c, 1, m, J)))
        mobile::arm_above_plane_row(P.arm[a], c == 0 ? k1[a] : k2[a], mobile::kAbovePlaneBodies, opening[a],
                                    P.table_top_z, P.collision_margin, f, J, Vars::cols(m), Vars::col(m, vr[a]),
                                    Vars::col(m, vq), lanes);
    }
  // --- every configuration against itself; its hand and fingers above the table top's plane
  // (out of both bases and the floor beside the table)
  for (int a = 0; a < 2; ++a)
    for (int c = 0; c < 2; ++c) {
      const int vq = c == 0 ? vq1[a] : vq2[a];
      const int m = (1 << vr[a]) | (1 << vq);
      if ((f = sink.begin(kSelfCollision, a * 2 + c, 1, m, J)))
        mobile::arm_self_row(P.arm[a], c == 0 ? k1[a] : k2[a], opening[a], P.self_collision_margin, f, J, Vars::cols(m),
                             Vars::col(m, vr[a]), Vars::col(m, vq), lanes);
    }
  for (int a = 0; a < 2; ++a)
    for (int c = 0; c < 2; ++c) {
      const int vq = c == 0 ? vq1[a] : vq2[a];
      const int m = (1 << vr[a]) | (1 << vq);
      if ((f = sink.begin(kHandAbovePlane, a * 2 + c, 1, m, J)))
        mobile::arm_above_plane_row(P.arm[a], c == 0 ? k1[a] : k2[a], mobile::kHandBodies, opening[a], P.table_top_z,
                                    T(0), f, J, Vars::cols(m), Vars::col(m, vr[a]), Vars::col(m, vq), lanes);
    }
  // --- A against B at the picks (both pick at the same keyframe), all bodies
  {
    const int m = (1 << kRA) | (1 << kRB) | (1 << kQA1) | (1 << kQB1);
    if ((f = sink.begin(kCollisionArmsPick, 0, 1, m, J)))
      mobile::arm_arm_row(P.arm[0], k1[0], mobile::kAllBodies, opening[0], P.arm[1], k1[1], mobile::kAllBodies,
                          opening[1], P.collision_margin, f, J, Vars::cols(m), Vars::col(m, kRA), Vars::col(m, kQA1),
                          Vars::col(m, kRB), Vars::col(m, kQB1), lanes);
  }
}

// The sink that writes f and J of every block consecutively (block_sinks.h).
template <class T>
using ArraySink = blocks::ArraySink<T, Vars>;

// The task's evaluation description (block_sinks.h): what TaskProblem and the kernels use.
struct Eval {
  using Vars = assembly::Vars;
  template <class T>
  using Params = assembly::Params<T>;
  template <class T, class Sink>
  DGCS_HD static void evaluate(const Params<T>& P, const T* x, Sink& sink) {
    assembly::evaluate(P, x, sink);
  }
};

}  // namespace dgcs::assembly
