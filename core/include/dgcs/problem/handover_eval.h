// The Handover constraint function phi(x; tau) and its exact Jacobian (paper, section 6.2 and
// Fig. 1/2a): two mobile Pandas move one box from its initial pose to a goal region; robot A
// picks it, both hold it at the handover, robot B places it. Written once for host and device
// (T = double inside Ipopt, float in the networks and on the GPU), from the shared rows of
// mobile_rows.h. docs/handover.md explains every constraint.
//
// Variables x (62 numbers, in this order):
//   p_h  [0, 7)    X_WH: the object at the handover (position, quat_wxyz)
//   p    [7, 14)   X_WP: the object's placement
//   r_a  [14, 17)  robot A's base (x, y, yaw)
//   r_b  [17, 20)  robot B's base
//   t_a  [20, 27)  X_OGa: A's grasp (the TCP in the object frame)
//   t_b  [27, 34)  X_OGb: B's grasp
//   q_a1 [34, 41)  A's joints at the pick
//   q_a2 [41, 48)  A's joints at the handover
//   q_b2 [48, 55)  B's joints at the handover
//   q_b3 [55, 62)  B's joints at the place
// Blocks, in evaluation order (E: phi = 0, I: phi <= 0; [a]/[b]: once per robot):
//   E quat_norm[p_h, p, t_a, t_b]; E place_upright, E place_height, I place_in_goal;
//   E grasp_axis, E grasp_center, I grasp_on_face, I grasp_palm_clear [a], [b];
//   E pick_position, E pick_orientation (A at q_a1 holds the object at its initial pose);
//   E handover_position, E handover_orientation [a], [b] (both hold it at p_h);
//   E place_position, E place_orientation (B at q_b3 holds it at p);
//   I collision_{pick, handover_a, handover_b, place}[box]: each configuration's nearest sphere
//     (all bodies) against the table and each obstacle; I collision_pick_object: A's links
//     (not hand, fingers) at the pick against the object's initial box; I collision_arms: A
//     against B at the handover, all bodies; I collision_handover_object[a], [b]: each arm's
//     links against the object at p_h; I collision_place_object: B's links against the placed
//     object; I object_handover_clear[box]: the object at p_h against table and obstacles (its
//     nearest sphere or corner: mobile::object_box_row);
//     I object_place_clear[obstacle]; I base_table[a], [b]; I base_base;
//   I arm_above_base_plane[pick, handover_a, handover_b, place]: each configuration's lowest
//     sphere of link2..link7 above the table top's plane (the bases' top), out of its own base.
#pragma once

#include "dgcs/math/box_distance.h"
#include "dgcs/problem/block_sinks.h"
#include "dgcs/math/se3.h"
#include "dgcs/problem/mobile_rows.h"
#include "dgcs/robot/panda.h"

namespace dgcs::handover {

enum Var { kPh = 0, kP, kRa, kRb, kTa, kTb, kQa1, kQa2, kQb2, kQb3, kNumVars };
// The variables as block_sinks.h describes them: Vars::cols / Vars::col give a block's columns.
using Vars = blocks::VarSizes<7, 7, 3, 3, 7, 7, 7, 7, 7, 7>;
DGCS_HD constexpr int var_size(int v) { return Vars::size(v); }
DGCS_HD constexpr int var_offset(int v) { return Vars::offset(v); }
constexpr int kNumX = 62;
static_assert(var_offset(kNumVars) == kNumX, "62 variables");
constexpr int kMaxObstacles = 16;

enum BlockKind {
  kQuatNorm,          // index: the variable (kPh, kP, kTa, kTb)
  kPlaceUpright, kPlaceHeight, kPlaceInGoal,
  kGraspAxis, kGraspCenter, kGraspOnFace, kGraspPalmClear,  // index: robot (0 a, 1 b)
  kPickPosition, kPickOrientation,
  kHandoverPosition, kHandoverOrientation,                  // index: robot
  kPlacePosition, kPlaceOrientation,
  kCollisionPick, kCollisionHandoverA, kCollisionHandoverB, kCollisionPlace,  // index: box (0 table, 1.. obstacles)
  kCollisionPickObject, kCollisionArms, kCollisionHandoverObject /* index: robot */, kCollisionPlaceObject,
  kObjectHandoverClear /* index: box */, kObjectPlaceClear /* index: obstacle */,
  kBaseTable /* index: robot */, kBaseBase,
  kArmAboveBasePlane /* index: configuration (0 pick, 1 handover a, 2 handover b, 3 place) */,
  kSelfCollision /* index: configuration */, kHandAbovePlane /* index: configuration */,
  kNumBlockKinds
};

template <class T>
struct Params {
  mobile::ArmGeom<T> arm[2];        // robot A, robot B (mounts: link0 on the base)
  mobile::ObjectGeom<T> object;
  BoxGeom<T> table;
  int n_obstacles = 0;
  BoxGeom<T> obstacles[kMaxObstacles];
  BoxGeom<T> object_init;           // the object at its initial pose
  Pose<T> X_WG;                     // the goal region's frame (centre, on the table top)
  T goal_half[2];
  T table_top_z;
  T collision_margin;
  T finger_pad_half;                // half side of the modelled finger pad (grasp_on_face) [m]
  T self_collision_margin;          // between an arm's own spheres
  T base_radius;                    // the bases' footprint discs
};


// The finger opening of a grasp: the object's side along its grasp axis.
template <class T>
DGCS_HD T grasp_opening(const Params<T>& P, const T* t) {
  return 2 * P.object.half[mobile::grasp_axis(P.object, t)];
}

// Evaluates every block in order. Sink: T* begin(int kind, int index, int rows, int var_mask, T*& J)
// returns the block's f and sets J (rows x Vars::cols(var_mask), zeroed) or nullptr; f = nullptr
// skips the block (nothing of it is computed: block_sinks.h).
template <class T, class Sink>
DGCS_HD void evaluate(const Params<T>& P, const T* x, Sink& sink) {
  using namespace mobile;
  const T* X[kNumVars];
  for (int v = 0; v < kNumVars; ++v) X[v] = x + var_offset(v);
  T* J;
  T* f;
  const auto lanes = blocks::lanes_of(sink);  // the collision rows' searches (block_lanes.h)
  auto bit = [](int v) { return 1 << v; };
  const T* const no_p = nullptr;

  // --- unit quaternions
  const int quat_vars[4] = {kPh, kP, kTa, kTb};
  for (int i = 0; i < 4; ++i) {
    const T* v = X[quat_vars[i]];
    if (!(f = sink.begin(kQuatNorm, quat_vars[i], 1, bit(quat_vars[i]), J))) continue;
    f[0] = v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6] - 1;
    if (J)
      for (int c = 0; c < 4; ++c) J[3 + c] = 2 * v[3 + c];
  }

  // --- placement: resting on the table (z axis vertical, either way up), in the goal region
  {
    const T* xp = X[kP];
    const Quat<T> q_p{xp[3], xp[4], xp[5], xp[6]};
    const Mat3<T> R_p = to_matrix(q_p);
    if ((f = sink.begin(kPlaceUpright, 0, 2, bit(kP), J))) {
      Vec3<T> dz[4];
      rotate_derivative(q_p, Vec3<T>{0, 0, 1}, dz);
      f[0] = R_p.m[0][2];
      f[1] = R_p.m[1][2];
      if (J)
        for (int c = 0; c < 4; ++c) { J[3 + c] = dz[c].x; J[7 + 3 + c] = dz[c].y; }
    }
    // the object's half extent along the world z: its z side when upright or flipped
    if ((f = sink.begin(kPlaceHeight, 0, 1, bit(kP), J))) {
      f[0] = xp[2] - P.table_top_z - P.object.half.z;
      if (J) J[2] = 1;
    }
    // the whole footprint (its 4 corners) inside the goal rectangle, as in Pick-and-Place
    if ((f = sink.begin(kPlaceInGoal, 0, 4, bit(kP), J)))
      mobile::footprint_in_goal_rows(P.object.half, P.X_WG, P.goal_half, xp, f, J, 7, 0);
  }

  // --- grasps
  for (int a = 0; a < 2; ++a) {
    const int vt = a == 0 ? kTa : kTb;
    const T* t = X[vt];
    if ((f = sink.begin(kGraspAxis, a, 2, bit(vt), J)))
      grasp_axis_rows(P.object, t, f, J, 7, 0);
    if ((f = sink.begin(kGraspCenter, a, 1, bit(vt), J)))
      grasp_center_row(P.object, t, f, J, 7, 0);
    if ((f = sink.begin(kGraspOnFace, a, 2, bit(vt), J)))
      grasp_on_face_rows(P.object, P.finger_pad_half, t, f, J, 7, 0);
    if ((f = sink.begin(kGraspPalmClear, a, 1, bit(vt), J)))
      grasp_palm_clear_row(P.object, P.arm[a], P.collision_margin, t, f, J, 7, 0);
  }

  // --- kinematics: the four keyframes
  panda::Kinematics<T> k_a1, k_a2, k_b2, k_b3;
  mobile_fk(P.arm[0], X[kRa], X[kQa1], k_a1);
  mobile_fk(P.arm[0], X[kRa], X[kQa2], k_a2);
  mobile_fk(P.arm[1], X[kRb], X[kQb2], k_b2);
  mobile_fk(P.arm[1], X[kRb], X[kQb3], k_b3);
  struct Key {
    const panda::Kinematics<T>* k;
    int r, q, t, p;  // variables; p < 0: the object's initial pose
    int kind_pos, kind_rot, index;
  };
  const Key keys[4] = {{&k_a1, kRa, kQa1, kTa, -1, kPickPosition, kPickOrientation, 0},
                       {&k_a2, kRa, kQa2, kTa, kPh, kHandoverPosition, kHandoverOrientation, 0},
                       {&k_b2, kRb, kQb2, kTb, kPh, kHandoverPosition, kHandoverOrientation, 1},
                       {&k_b3, kRb, kQb3, kTb, kP, kPlacePosition, kPlaceOrientation, 0}};
  for (const Key& K : keys) {
    const int m = bit(K.r) | bit(K.q) | bit(K.t) | (K.p >= 0 ? bit(K.p) : 0);
    const int ld = Vars::cols(m);
    const int cr = Vars::col(m, K.r), cq = Vars::col(m, K.q), ct = Vars::col(m, K.t), cp = K.p >= 0 ? Vars::col(m, K.p) : -1;
    const T* p = K.p >= 0 ? X[K.p] : no_p;
    if ((f = sink.begin(K.kind_pos, K.index, 3, m, J)))
      tcp_position_rows(*K.k, p, P.object_init.X_WB, X[K.t], f, J, ld, cr, cq, ct, cp);
    if ((f = sink.begin(K.kind_rot, K.index, 3, m, J)))
      tcp_orientation_rows(*K.k, p, P.object_init.X_WB, X[K.t], f, J, ld, cr, cq, ct, cp);
  }

  // --- collisions of each configuration with table and obstacles (per box: nearest sphere)
  const T open_a = grasp_opening(P, X[kTa]), open_b = grasp_opening(P, X[kTb]);
  // Configuration c (0 pick, 1 handover A, 2 handover B, 3 place): its kinematics, arm, base and
  // joints. Functions of c, not local tables indexed by c: with such tables the device read wrong
  // entries in the loops below (nvcc 13.0, -O3, sm_90, on an H100: arm_above_base_plane[handover_a]
  // came out over p_h and q_a2 instead of r_a and q_a2, and self_collision[handover_a] in double
  // over r_a alone; not reduced to a minimal case). GpuConstraints' layout check catches it.
  auto kin = [&](int c) -> const panda::Kinematics<T>& { return c == 0 ? k_a1 : c == 1 ? k_a2 : c == 2 ? k_b2 : k_b3; };
  auto arm_of = [](int c) { return c < 2 ? 0 : 1; };
  auto base_of = [](int c) { return c < 2 ? int(kRa) : int(kRb); };
  auto joints_of = [](int c) { return c == 0 ? int(kQa1) : c == 1 ? int(kQa2) : c == 2 ? int(kQb2) : int(kQb3); };
  for (int c = 0; c < 4; ++c) {
    const int m = bit(base_of(c)) | bit(joints_of(c));
    const int arm = arm_of(c);
    for (int box = 0; box <= P.n_obstacles; ++box) {
      if ((f = sink.begin(kCollisionPick + c, box, 1, m, J)))  // kCollisionPick, ...HandoverA, ...HandoverB, ...Place
        arm_box_row(P.arm[arm], kin(c), kAllBodies, arm == 0 ? open_a : open_b,
                    box == 0 ? P.table : P.obstacles[box - 1], P.collision_margin, f, J, 10, 0, 3, lanes);
    }
  }
  // A's links at the pick against the object it grasps (hand and fingers touch it)
  if ((f = sink.begin(kCollisionPickObject, 0, 1, bit(kRa) | bit(kQa1), J)))
    arm_box_row(P.arm[0], k_a1, kArmOnlyBodies, open_a, P.object_init, P.collision_margin, f, J, 10, 0, 3, lanes);
  // the two arms at the handover, all bodies (this keeps the grippers off each other too)
  {
    const int m = bit(kRa) | bit(kRb) | bit(kQa2) | bit(kQb2);
    if ((f = sink.begin(kCollisionArms, 0, 1, m, J)))
      arm_arm_row(P.arm[0], k_a2, kAllBodies, open_a, P.arm[1], k_b2, kAllBodies, open_b, P.collision_margin, f, J,
                  Vars::cols(m), Vars::col(m, kRa), Vars::col(m, kQa2), Vars::col(m, kRb), Vars::col(m, kQb2), lanes);
  }
  // each arm's links against the object at the handover (a moving box)
  for (int a = 0; a < 2; ++a) {
    const int vr = a == 0 ? kRa : kRb, vq = a == 0 ? kQa2 : kQb2;
    const int m = bit(kPh) | bit(vr) | bit(vq);
    if ((f = sink.begin(kCollisionHandoverObject, a, 1, m, J)))
      arm_moving_box_row(P.arm[a], a == 0 ? k_a2 : k_b2, kArmOnlyBodies, a == 0 ? open_a : open_b, P.object.half,
                         X[kPh], P.collision_margin, f, J, Vars::cols(m), Vars::col(m, vr), Vars::col(m, vq),
                         Vars::col(m, kPh), lanes);
  }
  // B's links at the place against the placed object
  {
    const int m = bit(kP) | bit(kRb) | bit(kQb3);
    if ((f = sink.begin(kCollisionPlaceObject, 0, 1, m, J)))
      arm_moving_box_row(P.arm[1], k_b3, kArmOnlyBodies, open_b, P.object.half, X[kP], P.collision_margin, f, J,
                         Vars::cols(m), Vars::col(m, kRb), Vars::col(m, kQb3), Vars::col(m, kP), lanes);
  }
  // the object at the handover clear of table and obstacles; placed, clear of the obstacles
  for (int box = 0; box <= P.n_obstacles; ++box) {
    if ((f = sink.begin(kObjectHandoverClear, box, 1, bit(kPh), J)))
      object_box_row(P.object, X[kPh], box == 0 ? P.table : P.obstacles[box - 1], P.collision_margin, f, J, 7, 0, lanes);
  }
  for (int o = 0; o < P.n_obstacles; ++o) {
    if ((f = sink.begin(kObjectPlaceClear, o, 1, bit(kP), J)))
      object_box_row(P.object, X[kP], P.obstacles[o], P.collision_margin, f, J, 7, 0, lanes);
  }
  // the bases: off the table, apart
  for (int a = 0; a < 2; ++a) {
    const int vr = a == 0 ? kRa : kRb;
    if ((f = sink.begin(kBaseTable, a, 1, bit(vr), J)))
      base_box_row(X[vr], P.base_radius, P.table, P.collision_margin, f, J, 3, 0);
  }
  if ((f = sink.begin(kBaseBase, 0, 1, bit(kRa) | bit(kRb), J)))
    base_base_row(X[kRa], X[kRb], P.base_radius, P.collision_margin, f, J, 6, 0, 3);
  // every configuration's links 2-7 above the table top's plane (out of its own base and the floor)
  for (int c = 0; c < 4; ++c) {
    const int arm = arm_of(c);
    if ((f = sink.begin(kArmAboveBasePlane, c, 1, bit(base_of(c)) | bit(joints_of(c)), J)))
      arm_above_plane_row(P.arm[arm], kin(c), kAbovePlaneBodies, arm == 0 ? open_a : open_b, P.table_top_z,
                          P.collision_margin, f, J, 10, 0, 3, lanes);
  }
  // each configuration against itself; its hand and fingers above the table top's plane (out
  // of both bases and the floor beside the table)
  for (int c = 0; c < 4; ++c) {
    const int arm = arm_of(c);
    if ((f = sink.begin(kSelfCollision, c, 1, bit(base_of(c)) | bit(joints_of(c)), J)))
      arm_self_row(P.arm[arm], kin(c), arm == 0 ? open_a : open_b, P.self_collision_margin, f, J, 10, 0, 3, lanes);
  }
  for (int c = 0; c < 4; ++c) {
    const int arm = arm_of(c);
    if ((f = sink.begin(kHandAbovePlane, c, 1, bit(base_of(c)) | bit(joints_of(c)), J)))
      arm_above_plane_row(P.arm[arm], kin(c), kHandBodies, arm == 0 ? open_a : open_b, P.table_top_z, T(0), f, J, 10,
                          0, 3, lanes);
  }
}

// The sink that writes f and J of every block consecutively (block_sinks.h).
template <class T>
using ArraySink = blocks::ArraySink<T, Vars>;

// The task's evaluation description (block_sinks.h): what TaskProblem and the kernels use.
struct Eval {
  using Vars = handover::Vars;
  template <class T>
  using Params = handover::Params<T>;
  template <class T, class Sink>
  DGCS_HD static void evaluate(const Params<T>& P, const T* x, Sink& sink) {
    handover::evaluate(P, x, sink);
  }
};

}  // namespace dgcs::handover
