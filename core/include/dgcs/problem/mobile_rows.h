// Constraint rows shared by the two-robot tasks (assembly, handover): mobile Pandas, grasps of
// box objects, collisions between arms, boxes, moving objects and bases. Written once for host
// and device (T = double inside Ipopt, float in the networks and on the GPU).
//
// Every function writes rows into f and, when J is not
// null, their derivatives into a row-major block J with leading dimension `ld`; the c_* arguments
// are the first column, inside that block, of each variable the rows depend on (a block's
// columns are its variables in ascending variable order, as in Problem's layout). J must be
// zeroed by the caller (the sinks do); functions only add to their own entries (+=, so two
// column ranges may even coincide). A negative c_* column: that variable's derivatives are not
// written. Tested in tests/test_mobile_rows.cpp (Jacobians vs central differences, base included).
//
// The collision rows search their candidates (spheres, sphere pairs, corners) over the lanes of
// `L` (block_lanes.h): SerialLanes, the default, is the plain serial scan; every lane count
// gives the same bits. Spheres are taken in index order, which is body order (body_begin).
//
// Conventions:
//   base r = (x, y, yaw) of the planar base frame B = Trans(x, y, 0) RotZ(yaw); the arm's link0
//   sits at X_B_link0 = ArmGeom::X_mount (a height above the floor plane z = 0 of B, which is
//   the table top's plane: link0 at the table top's height; check_two_robot_scene refuses
//   scenes whose mounts are elsewhere).
//   pose variables: 7 values, position then quat_wxyz.
//   grasp t = X_OG: the TCP frame in the object frame (as in Pick-and-Place).
#pragma once

#include "dgcs/math/box_distance.h"
#include "dgcs/math/se3.h"
#include "dgcs/problem/block_lanes.h"
#include "dgcs/robot/panda.h"

namespace dgcs {
struct Scene;
struct PoseWxyz;
}

namespace dgcs::mobile {

constexpr double kBaseRadius = 0.25;   // the mobile base's footprint: a disc around link0 [m]
constexpr int kMaxObjectSpheres = 64;

// One mobile Panda's constant data: its mount and a copy of its collision spheres (so device
// code reads no host tables).
template <class T>
struct ArmGeom {
  Pose<T> X_mount;                      // X_B_link0
  int sphere_body[panda::kNumSpheres];
  int sphere_frame[panda::kNumSpheres];
  Vec3<T> sphere_c[panda::kNumSpheres];
  T sphere_r[panda::kNumSpheres];
  int sphere_finger[panda::kNumSpheres];
  int body_begin[panda::kNumBodies + 1];
};

// A box object: its half sides, which axes fit the gripper, its spheres (for object-vs-box
// rows, in its own frame, all of radius sphere_r).
template <class T>
struct ObjectGeom {
  Vec3<T> half;
  int graspable[3];
  int n_spheres = 0;
  Vec3<T> sphere_c[kMaxObjectSpheres];
  T sphere_r;
};

// Bit masks of panda bodies (bit b = body b).
constexpr int kAllBodies = (1 << panda::kNumBodies) - 1;
constexpr int kArmOnlyBodies = (1 << panda::kBodyHand) - 1;  // link0..link7: not hand, fingers
// link2..link7: the bodies that arm_above_plane_row keeps above the base's top plane (link0 and
// link1 stand on the base; hand and fingers reach objects just above the table top and are
// covered by the table rows).
constexpr int kAbovePlaneBodies = kArmOnlyBodies & ~((1 << 2) - 1);

namespace detail {

// Adds sign * dot(g, cols[d]) for every dof d of k to a Jacobian row: base dofs at c_r, arm
// joints at c_q (a negative column: not written).
template <class T>
DGCS_HD void add_dof_row(const panda::Kinematics<T>& k, const Vec3<T>* cols, Vec3<T> g, T sign, T* Jrow, int c_r,
                         int c_q) {
  for (int d = 0; d < k.n_dof(); ++d) {
    const bool base = d < k.n_base;
    const int c = base ? c_r + d : c_q + d - k.n_base;
    if ((base ? c_r : c_q) < 0) continue;
    Jrow[c] += sign * dot(g, cols[d]);
  }
}

// Signed distance of a point u (box frame) to an axis-aligned box of half sides h, and its
// gradient (the rule of point_box_distance, in the box's own frame).
template <class T>
DGCS_HD T local_box_distance(Vec3<T> u, Vec3<T> h, Vec3<T>& g) {
  const BoxGeom<T> b{Pose<T>::identity(), h};
  return point_box_distance(b, u, g);
}

template <class T>
DGCS_HD Vec3<T> tcp_target(const T* p, const Pose<T>& X_WO, const T* t, Mat3<T>& R_O) {
  const Vec3<T> pt{t[0], t[1], t[2]};
  if (p) {
    R_O = to_matrix(Quat<T>{p[3], p[4], p[5], p[6]});
    return R_O * pt + Vec3<T>{p[0], p[1], p[2]};
  }
  R_O = X_WO.R;
  return X_WO * pt;
}

// The clearance row margin - d of a point c_local fixed in the frame of a pose variable
// (position, quat_wxyz q at column c_pose), d its distance and g = dd/dc_world: writes f and
// subtracts dd/dpose from the Jacobian row.
template <class T>
DGCS_HD void attached_point_clearance(T margin, T d, Vec3<T> g, Quat<T> q, Vec3<T> c_local, T* f, T* J, int c_pose) {
  f[0] = margin - d;
  if (!J) return;
  Vec3<T> dc[4];
  rotate_derivative(q, c_local, dc);
  for (int c = 0; c < 3; ++c) J[c_pose + c] -= g[c];
  for (int c = 0; c < 4; ++c) J[c_pose + 3 + c] -= dot(g, dc[c]);
}

}  // namespace detail

// Forward kinematics of a mobile arm at base r (3) and joints q (7); k.n_base = 3.
template <class T>
DGCS_HD void mobile_fk(const ArmGeom<T>& A, const T* r, const T* q, panda::Kinematics<T>& k) {
  panda::forward_kinematics(q, r, A.X_mount, k);
}

// The sphere s of the arm in the world for a finger opening (the gap between the fingers, m).
template <class T>
DGCS_HD Vec3<T> arm_sphere_world(const ArmGeom<T>& A, const panda::Kinematics<T>& k, int s, T opening) {
  const Vec3<T> c{A.sphere_c[s].x, A.sphere_c[s].y + T(A.sphere_finger[s]) * opening / 2, A.sphere_c[s].z};
  return k.X_W[A.sphere_frame[s]] * c;
}

// ---- grasp rows (t = X_OG, 7 values; c_t its first column) ---------------------------------
// The grasp axis: the graspable object axis closest to the fingers' closing direction (the TCP's
// y axis in the object frame); 0 when none fits (problem builders refuse such objects).
template <class T>
DGCS_HD int grasp_axis(const ObjectGeom<T>& O, const T* t) {
  const Vec3<T> g = to_matrix(Quat<T>{t[3], t[4], t[5], t[6]}).col(1);
  int best = -1;
  T best_abs = T(-1);
  for (int k = 0; k < 3; ++k) {
    const T a = g[k] < 0 ? -g[k] : g[k];
    if (O.graspable[k] && a > best_abs) { best = k; best_abs = a; }
  }
  return best < 0 ? 0 : best;
}

// E, 2 rows: the closing direction along the grasp axis (its other two components zero).
template <class T>
DGCS_HD void grasp_axis_rows(const ObjectGeom<T>& O, const T* t, T* f, T* J, int ld, int c_t) {
  const Quat<T> q{t[3], t[4], t[5], t[6]};
  const Vec3<T> g = to_matrix(q).col(1);
  const int ka = grasp_axis(O, t), ki = ka == 0 ? 1 : 0, kj = ka == 2 ? 1 : 2;
  f[0] = g[ki];
  f[1] = g[kj];
  if (!J) return;
  Vec3<T> dg[4];
  rotate_derivative(q, Vec3<T>{0, 1, 0}, dg);
  for (int c = 0; c < 4; ++c) {
    J[c_t + 3 + c] += dg[c][ki];
    J[ld + c_t + 3 + c] += dg[c][kj];
  }
}

// E, 1 row: the TCP midway between the two faces (its coordinate along the grasp axis zero).
template <class T>
DGCS_HD void grasp_center_row(const ObjectGeom<T>& O, const T* t, T* f, T* J, int ld, int c_t) {
  (void)ld;
  const int ka = grasp_axis(O, t);
  f[0] = t[ka];
  if (J) J[c_t + ka] += 1;
}

// How far the finger pad (grasp_on_face_rows) reaches from the TCP along the object's axis i for
// the grasp rotation R = R_OG: pad (|R_i0| + |R_i2|). The mode seeders place the TCP with it.
template <class T>
DGCS_HD T finger_pad_reach(const Mat3<T>& R, int i, T pad) {
  return pad * ((R.m[i][0] < 0 ? -R.m[i][0] : R.m[i][0]) + (R.m[i][2] < 0 ? -R.m[i][2] : R.m[i][2]));
}

// The largest turn |tilt| of the pad about the closing axis at which it still fits a face of half
// side h along the turned axes: pad (|cos| + |sin|) <= h, i.e. sqrt(2) pad sin(|tilt| + 45 deg) <=
// h. pi/4 (any turn) where h >= sqrt(2) pad; 0 where h <= pad (no turn helps: the pad is wider than
// the face). The mode seeders clamp their sampled tilt to it so that small faces keep the row.
inline double finger_pad_max_tilt(double h, double pad) {
  const double kQuarter = 0.78539816339744831;
  if (!(pad > 0) || h >= pad * 1.4142135623730951) return kQuarter;
  if (h <= pad) return 0.0;
  return std::asin(h / (pad * 1.4142135623730951)) - kQuarter;
}

// I, 2 rows: the finger pad wholly on the faces. The pad is modelled as a square of half side
// `pad` centred on the TCP in the fingers' plane (G's x-z plane) and turned with the grasp; along
// a face axis i its outermost point is |t_i| + e_i, e_i = pad (|R_i0| + |R_i2|) (R = R_OG, so
// e_i = pad for a grasp square to the face and up to sqrt(2) pad at 45 degrees). Row (m^2, smooth
// in t): t_i^2 - d_i |d_i|, d_i = h_i - e_i: <= 0 exactly when |t_i| + e_i <= h_i, and positive
// (violated) where the pad cannot fit at that turn (d_i < 0). e_i is piecewise smooth in the
// quaternion (a switch where R_i0 or R_i2 changes sign); the Jacobian is one piece's there.
template <class T>
DGCS_HD void grasp_on_face_rows(const ObjectGeom<T>& O, T pad, const T* t, T* f, T* J, int ld, int c_t) {
  const int ka = grasp_axis(O, t), ki = ka == 0 ? 1 : 0, kj = ka == 2 ? 1 : 2;
  const Quat<T> q{t[3], t[4], t[5], t[6]};
  const Mat3<T> R = to_matrix(q);
  Vec3<T> dx[4], dz[4];
  if (J) {
    rotate_derivative(q, Vec3<T>{1, 0, 0}, dx);
    rotate_derivative(q, Vec3<T>{0, 0, 1}, dz);
  }
  const int axes[2] = {ki, kj};
  for (int r = 0; r < 2; ++r) {
    const int i = axes[r];
    const T sx = R.m[i][0] < 0 ? T(-1) : T(1), sz = R.m[i][2] < 0 ? T(-1) : T(1);
    const T d = O.half[i] - finger_pad_reach(R, i, pad);
    const T ad = d < 0 ? -d : d;
    f[r] = t[i] * t[i] - d * ad;
    if (!J) continue;
    T* row = J + r * ld;
    row[c_t + i] += 2 * t[i];
    // d(-d |d|)/de = 2 |d|, de/dq_c = pad (sx dR_i0/dq_c + sz dR_i2/dq_c)
    for (int c = 0; c < 4; ++c) row[c_t + 3 + c] += 2 * ad * pad * (sx * dx[c][i] + sz * dz[c][i]);
  }
}

// I, 1 row: the hand's (palm's) spheres clear of the object by `margin`.
template <class T>
DGCS_HD void grasp_palm_clear_row(const ObjectGeom<T>& O, const ArmGeom<T>& A, T margin, const T* t, T* f, T* J,
                                  int ld, int c_t) {
  (void)ld;
  const Quat<T> q{t[3], t[4], t[5], t[6]};
  const Mat3<T> R = to_matrix(q);
  const Vec3<T> pt{t[0], t[1], t[2]};
  T dmin = T(1e30);
  Vec3<T> gmin{0, 0, 0}, cmin{0, 0, 0};
  for (int s = A.body_begin[panda::kBodyHand]; s < A.body_begin[panda::kBodyHand + 1]; ++s) {
    // hand spheres are given in the hand frame; the TCP frame is the hand moved along its z
    const Vec3<T> cG{A.sphere_c[s].x, A.sphere_c[s].y, A.sphere_c[s].z - T(panda::kTcpOffset)};
    Vec3<T> g;
    const T d = detail::local_box_distance(R * cG + pt, O.half, g) - A.sphere_r[s];
    if (d < dmin) { dmin = d; gmin = g; cmin = cG; }
  }
  detail::attached_point_clearance(margin, dmin, gmin, q, cmin, f, J, c_t);
}

// ---- kinematic rows: the TCP at X_WO * t --------------------------------------------------
// E, 3 rows: tcp(k) - X_WO * t_position. The object pose is a variable p (7 values, c_p >= 0)
// or, with p == nullptr, the constant X_WO. c_r, c_q: the arm's base and joint columns.
template <class T>
DGCS_HD void tcp_position_rows(const panda::Kinematics<T>& k, const T* p, const Pose<T>& X_WO, const T* t, T* f,
                               T* J, int ld, int c_r, int c_q, int c_t, int c_p) {
  Mat3<T> R_O;
  const Vec3<T> target = detail::tcp_target(p, X_WO, t, R_O);
  const Vec3<T> tcp = k.X_W[panda::kTcp].p;
  for (int r = 0; r < 3; ++r) f[r] = tcp[r] - target[r];
  if (!J) return;
  Vec3<T> cols[panda::kMaxDof];
  point_jacobian(k, panda::kTcp, tcp, cols);
  Vec3<T> dpt[4];
  if (p) rotate_derivative(Quat<T>{p[3], p[4], p[5], p[6]}, Vec3<T>{t[0], t[1], t[2]}, dpt);
  for (int r = 0; r < 3; ++r) {
    T* row = J + r * ld;
    const Vec3<T> e{T(r == 0), T(r == 1), T(r == 2)};
    detail::add_dof_row(k, cols, e, T(1), row, c_r, c_q);
    if (c_t >= 0)
      for (int c = 0; c < 3; ++c) row[c_t + c] -= R_O.m[r][c];
    if (p && c_p >= 0) {
      row[c_p + r] -= 1;
      for (int c = 0; c < 4; ++c) row[c_p + 3 + c] -= dpt[c][r];
    }
  }
}

// E, 3 rows: vec(conj(q_t) * conj(q_WO) * q_tcp) (zero when R_tcp = R_WO R_t, either sign).
template <class T>
DGCS_HD void tcp_orientation_rows(const panda::Kinematics<T>& k, const T* p, const Pose<T>& X_WO, const T* t, T* f,
                                  T* J, int ld, int c_r, int c_q, int c_t, int c_p) {
  const Quat<T> q_t{t[3], t[4], t[5], t[6]};
  const Quat<T> q_O = p ? Quat<T>{p[3], p[4], p[5], p[6]} : to_quat(X_WO.R);
  const Quat<T> q_tcp = k.quat_W[panda::kTcp];
  const Quat<T> B = conj(q_O) * q_tcp;
  const Quat<T> err = conj(q_t) * B;
  f[0] = err.x; f[1] = err.y; f[2] = err.z;
  if (!J) return;
  for (int c = 0; c < 4; ++c) {
    const Quat<T> e = conj(Quat<T>{T(c == 0), T(c == 1), T(c == 2), T(c == 3)});
    if (c_t >= 0) {
      const Quat<T> d = e * B;
      J[0 * ld + c_t + 3 + c] += d.x; J[1 * ld + c_t + 3 + c] += d.y; J[2 * ld + c_t + 3 + c] += d.z;
    }
    if (p && c_p >= 0) {
      const Quat<T> d = conj(q_t) * (e * q_tcp);
      J[0 * ld + c_p + 3 + c] += d.x; J[1 * ld + c_p + 3 + c] += d.y; J[2 * ld + c_p + 3 + c] += d.z;
    }
  }
  Vec3<T> w[panda::kMaxDof];
  rotation_jacobian(k, panda::kTcp, w);
  const Quat<T> A = conj(q_t) * conj(q_O);
  for (int d = 0; d < k.n_dof(); ++d) {
    const bool base = d < k.n_base;
    const int c0 = base ? c_r : c_q;
    if (c0 < 0) continue;
    const int c = c0 + (base ? d : d - k.n_base);
    const Quat<T> dq = Quat<T>{0, w[d].x / 2, w[d].y / 2, w[d].z / 2} * q_tcp;
    const Quat<T> e = A * dq;
    J[0 * ld + c] += e.x; J[1 * ld + c] += e.y; J[2 * ld + c] += e.z;
  }
}

// ---- collision rows (I, 1 row each: margin - distance) ------------------------------------
// The nearest sphere of the arm's bodies in `body_mask` to a fixed box.
template <class T, class Lanes = blocks::SerialLanes>
DGCS_HD void arm_box_row(const ArmGeom<T>& A, const panda::Kinematics<T>& k, int body_mask, T opening,
                         const BoxGeom<T>& box, T margin, T* f, T* J, int ld, int c_r, int c_q, const Lanes& L = Lanes{}) {
  (void)ld;
  T dmin = T(1e30);
  Vec3<T> gmin{0, 0, 0}, cmin{0, 0, 0};
  int smin = -1;
  for (int s = L.lane(); s < panda::kNumSpheres; s += L.count()) {
    if (!(body_mask & (1 << A.sphere_body[s]))) continue;
    const Vec3<T> c = arm_sphere_world(A, k, s, opening);
    Vec3<T> g;
    const T d = point_box_distance(box, c, g) - A.sphere_r[s];
    if (d < dmin) { dmin = d; gmin = g; cmin = c; smin = s; }
  }
  const int src = L.argmin(dmin, smin);
  gmin = L.from(gmin, src);
  cmin = L.from(cmin, src);
  const int fmin = smin >= 0 ? A.sphere_frame[smin] : 0;
  f[0] = margin - dmin;
  if (!J) return;
  Vec3<T> cols[panda::kMaxDof];
  point_jacobian(k, fmin, cmin, cols);
  detail::add_dof_row(k, cols, gmin, T(-1), J, c_r, c_q);
}

// The same against a box (half sides `half`) whose pose is the variable p (7 values).
template <class T, class Lanes = blocks::SerialLanes>
DGCS_HD void arm_moving_box_row(const ArmGeom<T>& A, const panda::Kinematics<T>& k, int body_mask, T opening,
                                Vec3<T> half, const T* p, T margin, T* f, T* J, int ld, int c_r, int c_q, int c_p,
                                const Lanes& L = Lanes{}) {
  (void)ld;
  // the box frame: u = R(q_p)^T (c - pos_p), R the polynomial rotation of the (near-unit) q_p
  const Quat<T> q{p[3], p[4], p[5], p[6]};
  const Mat3<T> R = to_matrix(q);
  const Vec3<T> pos{p[0], p[1], p[2]};
  T dmin = T(1e30);
  Vec3<T> gmin{0, 0, 0}, cmin{0, 0, 0};
  int smin = -1;
  for (int s = L.lane(); s < panda::kNumSpheres; s += L.count()) {
    if (!(body_mask & (1 << A.sphere_body[s]))) continue;
    const Vec3<T> c = arm_sphere_world(A, k, s, opening);
    Vec3<T> g;
    const T d = detail::local_box_distance(mul_transpose(R, c - pos), half, g) - A.sphere_r[s];
    if (d < dmin) { dmin = d; gmin = g; cmin = c; smin = s; }
  }
  const int src = L.argmin(dmin, smin);
  gmin = L.from(gmin, src);
  cmin = L.from(cmin, src);
  const int fmin = smin >= 0 ? A.sphere_frame[smin] : 0;
  f[0] = margin - dmin;
  if (!J) return;
  // d(distance)/dc = R g_local, d/dpos = -R g_local, d/dq_k = (dR/dq_k g_local) . (c - pos)
  const Vec3<T> gW = R * gmin;
  Vec3<T> cols[panda::kMaxDof];
  point_jacobian(k, fmin, cmin, cols);
  detail::add_dof_row(k, cols, gW, T(-1), J, c_r, c_q);
  if (c_p < 0) return;
  Vec3<T> dR[4];
  rotate_derivative(q, gmin, dR);
  for (int c = 0; c < 3; ++c) J[c_p + c] += gW[c];
  for (int c = 0; c < 4; ++c) J[c_p + 3 + c] -= dot(dR[c], cmin - pos);
}

namespace detail {

// The nearest pair of spheres (sa of arm A, sb of arm B) over the pairs with sb's body in
// partners(sa) (a bit mask of B's bodies; 0: sa pairs with nothing), in (sa, sb) order: the
// candidate sa * N + sb, the first nearest winning (the pruning skips only pairs that cannot be
// nearer). mask_b: the bodies of B any sa may pair with (whose centres are needed). Over the
// lanes of L (block_lanes.h): lane l computes the centres of spheres l, l + count, ... of both
// arms only, and the sb loop fetches sphere sb's from its lane (every lane runs it: collective
// fetches). dmin: margin-free distance (1e30 and pmin -1 when no pair exists); ca, cb: the
// pair's centres in the world.
template <class T, class Lanes, class Partners>
DGCS_HD void nearest_sphere_pair(const ArmGeom<T>& A, const panda::Kinematics<T>& ka, T opening_a, const ArmGeom<T>& B,
                                 const panda::Kinematics<T>& kb, T opening_b, int mask_b, const Partners& partners,
                                 const Lanes& L, T& dmin, int& pmin, Vec3<T>& ca_min, Vec3<T>& cb_min) {
  constexpr int N = panda::kNumSpheres;
  dmin = T(1e30);
  pmin = -1;
  ca_min = cb_min = Vec3<T>{0, 0, 0};
  auto pair = [&](int sa, const Vec3<T>& ca, int sb, const Vec3<T>& cb) {
    const Vec3<T> d = ca - cb;
    const T rr = A.sphere_r[sa] + B.sphere_r[sb];
    const T bound = dmin + rr;  // skip the square root when the pair cannot be nearer
    const T d2 = dot(d, d);
    if (bound > 0 && d2 >= bound * bound) return;
    const T dist = std::sqrt(d2) - rr;
    if (dist < dmin) { dmin = dist; pmin = sa * N + sb; }
  };
  if constexpr (Lanes::count() == 1) {
    Vec3<T> cb[N];  // the centres of b's spheres once
    for (int s = 0; s < N; ++s)
      if (mask_b & (1 << B.sphere_body[s])) cb[s] = arm_sphere_world(B, kb, s, opening_b);
    for (int sa = 0; sa < N; ++sa) {
      const int with = partners(sa);
      if (!with) continue;
      const Vec3<T> ca = arm_sphere_world(A, ka, sa, opening_a);
      for (int sb = 0; sb < N; ++sb)
        if (with & (1 << B.sphere_body[sb])) pair(sa, ca, sb, cb[sb]);
    }
    if (pmin >= 0) {  // the same call on the same inputs: the scan's bits
      ca_min = arm_sphere_world(A, ka, pmin / N, opening_a);
      cb_min = cb[pmin % N];
    }
  } else {
    constexpr int kOwn = (N + Lanes::count() - 1) / Lanes::count();
    Vec3<T> own_a[kOwn], own_b[kOwn];
    int with[kOwn];
    for (int r = 0; r < kOwn; ++r) {
      const int s = L.lane() + r * L.count();
      with[r] = s < N ? partners(s) : 0;
      own_a[r] = with[r] ? arm_sphere_world(A, ka, s, opening_a) : Vec3<T>{0, 0, 0};
      own_b[r] = s < N && (mask_b & (1 << B.sphere_body[s])) ? arm_sphere_world(B, kb, s, opening_b) : Vec3<T>{0, 0, 0};
    }
    for (int r = 0; r < kOwn; ++r) {
      const int sa = L.lane() + r * L.count();
      for (int sb = 0; sb < N; ++sb) {
        const Vec3<T> cb = L.from(own_b[sb / L.count()], sb % L.count());
        if (with[r] & (1 << B.sphere_body[sb])) pair(sa, own_a[r], sb, cb);
      }
    }
    L.argmin(dmin, pmin);
    if (pmin >= 0) {  // warp-uniform after argmin
      const int sa = pmin / N, sb = pmin % N;
      ca_min = L.from(own_a[sa / L.count()], sa % L.count());
      cb_min = L.from(own_b[sb / L.count()], sb % L.count());
    }
  }
}

// The Jacobian of margin - |ca - cb| (+ radii) for the pair's spheres on frames fa of ka, fb of kb.
template <class T>
DGCS_HD void sphere_pair_jacobian(const panda::Kinematics<T>& ka, int fa, Vec3<T> ca, int c_ra, int c_qa,
                                  const panda::Kinematics<T>& kb, int fb, Vec3<T> cb, int c_rb, int c_qb, T* J) {
  Vec3<T> n = ca - cb;
  const T len = norm(n);
  n = len > T(0) ? T(1) / len * n : Vec3<T>{0, 0, 1};
  Vec3<T> cols[panda::kMaxDof];
  point_jacobian(ka, fa, ca, cols);
  add_dof_row(ka, cols, n, T(-1), J, c_ra, c_qa);
  point_jacobian(kb, fb, cb, cols);
  add_dof_row(kb, cols, n, T(1), J, c_rb, c_qb);
}

}  // namespace detail

// The nearest pair of spheres of two arms (bodies in mask_a of arm a, mask_b of arm b).
template <class T, class Lanes = blocks::SerialLanes>
DGCS_HD void arm_arm_row(const ArmGeom<T>& A, const panda::Kinematics<T>& ka, int mask_a, T opening_a,
                         const ArmGeom<T>& B, const panda::Kinematics<T>& kb, int mask_b, T opening_b, T margin, T* f,
                         T* J, int ld, int c_ra, int c_qa, int c_rb, int c_qb, const Lanes& L = Lanes{}) {
  (void)ld;
  constexpr int N = panda::kNumSpheres;
  T dmin;
  int pmin;
  Vec3<T> ca, cb;
  const auto partners = [&](int sa) { return mask_a & (1 << A.sphere_body[sa]) ? mask_b : 0; };
  detail::nearest_sphere_pair(A, ka, opening_a, B, kb, opening_b, mask_b, partners, L, dmin, pmin, ca, cb);
  if (pmin < 0) {  // empty masks: nothing to keep apart
    f[0] = margin - T(1e30);
    return;
  }
  f[0] = margin - dmin;
  if (!J) return;
  detail::sphere_pair_jacobian(ka, A.sphere_frame[pmin / N], ca, c_ra, c_qa, kb, B.sphere_frame[pmin % N], cb, c_rb, c_qb,
                               J);
}

// The object at the variable pose p against a fixed box: the nearest of its spheres and of its 8
// corners (points of radius 0). The spheres (radius half the smallest side) leave a box corner
// up to ~0.73 r outside every sphere; the corners make the row measure the object's true extent
// where a corner is nearest (a box resting on or tilted into the table), the spheres cover the
// faces and edges in between.
template <class T, class Lanes = blocks::SerialLanes>
DGCS_HD void object_box_row(const ObjectGeom<T>& O, const T* p, const BoxGeom<T>& box, T margin, T* f, T* J, int ld,
                            int c_p, const Lanes& L = Lanes{}) {
  (void)ld;
  const Quat<T> q{p[3], p[4], p[5], p[6]};
  const Mat3<T> R = to_matrix(q);
  const Vec3<T> pos{p[0], p[1], p[2]};
  // candidates: the spheres 0 .. n_spheres - 1, then the 8 corners
  T dmin = T(1e30);
  Vec3<T> gmin{0, 0, 0}, cmin{0, 0, 0};
  int imin = -1;
  for (int s = L.lane(); s < O.n_spheres; s += L.count()) {
    Vec3<T> g;
    const T d = point_box_distance(box, R * O.sphere_c[s] + pos, g) - O.sphere_r;
    if (d < dmin) { dmin = d; gmin = g; cmin = O.sphere_c[s]; imin = s; }
  }
  for (int c = L.lane(); c < 8; c += L.count()) {
    const Vec3<T> corner{c & 1 ? O.half.x : -O.half.x, c & 2 ? O.half.y : -O.half.y, c & 4 ? O.half.z : -O.half.z};
    Vec3<T> g;
    const T d = point_box_distance(box, R * corner + pos, g);
    if (d < dmin) { dmin = d; gmin = g; cmin = corner; imin = O.n_spheres + c; }
  }
  const int src = L.argmin(dmin, imin);
  gmin = L.from(gmin, src);
  cmin = L.from(cmin, src);
  detail::attached_point_clearance(margin, dmin, gmin, q, cmin, f, J, c_p);
}

// The lowest sphere of the bodies in `body_mask` at least `margin` above the plane z = z_plane
// (the table top's plane: the mobile base's top, link0's height): margin + r_s - (c_z(s) -
// z_plane) for the sphere s of largest value. It keeps the arm out of its own base and out of
// the floor below the table top, which no box row covers. The base (x, y, yaw) does not change a
// height, so its columns are zero (written, as the other rows' are).
template <class T, class Lanes = blocks::SerialLanes>
DGCS_HD void arm_above_plane_row(const ArmGeom<T>& A, const panda::Kinematics<T>& k, int body_mask, T opening,
                                 T z_plane, T margin, T* f, T* J, int ld, int c_r, int c_q, const Lanes& L = Lanes{}) {
  (void)ld;
  // the largest v as the smallest -v (negation is exact; ties to the first sphere either way)
  T wmin = T(1e30);
  Vec3<T> cmax{0, 0, 0};
  int smax = -1;
  for (int s = L.lane(); s < panda::kNumSpheres; s += L.count()) {
    if (!(body_mask & (1 << A.sphere_body[s]))) continue;
    const Vec3<T> c = arm_sphere_world(A, k, s, opening);
    const T w = -(A.sphere_r[s] - (c.z - z_plane));
    if (w < wmin) { wmin = w; cmax = c; smax = s; }
  }
  const int src = L.argmin(wmin, smax);
  cmax = L.from(cmax, src);
  const T vmax = -wmin;
  const int fmax = smax >= 0 ? A.sphere_frame[smax] : -1;
  if (fmax < 0) {  // an empty mask: nothing to keep up
    f[0] = margin - T(1e30);
    return;
  }
  f[0] = margin + vmax;
  if (!J) return;
  Vec3<T> cols[panda::kMaxDof];
  point_jacobian(k, fmax, cmax, cols);
  detail::add_dof_row(k, cols, Vec3<T>{0, 0, 1}, T(-1), J, c_r, c_q);
}

// I, 4 rows [m]: the footprint of a box object resting at the pose p (its x-y rectangle, half
// sides half.x, half.y: the object's z axis is vertical by place_upright) inside the goal
// rectangle (frame X_WG, half sides goal_half): for each of the goal's sides +x, -x, +y, -y the
// outermost of the 4 footprint corners, max_c (+-u_c) - goal_half, u_c the corner in the goal's
// frame (piecewise linear in the corner's position: the outermost corner switches).
template <class T>
DGCS_HD void footprint_in_goal_rows(Vec3<T> half, const Pose<T>& X_WG, const T* goal_half, const T* p, T* f, T* J,
                                    int ld, int c_p) {
  const Quat<T> q{p[3], p[4], p[5], p[6]};
  const Mat3<T> R = to_matrix(q);
  const Vec3<T> pos{p[0], p[1], p[2]};
  for (int r = 0; r < 4; ++r) {
    const int axis = r / 2;             // goal x, goal x, goal y, goal y
    const T s = r % 2 == 0 ? T(1) : T(-1);
    T best = T(-1e30);
    Vec3<T> best_c{0, 0, 0};
    for (int c = 0; c < 4; ++c) {
      const Vec3<T> corner{c & 1 ? half.x : -half.x, c & 2 ? half.y : -half.y, T(0)};
      const Vec3<T> u = mul_transpose(X_WG.R, R * corner + pos - X_WG.p);
      if (s * u[axis] > best) { best = s * u[axis]; best_c = corner; }
    }
    f[r] = best - goal_half[axis];
    if (!J) continue;
    // d u[axis] / d pos = R_G column axis; d / d q_k = R_G column axis . (dR/dq_k corner)
    const Vec3<T> g{X_WG.R.m[0][axis], X_WG.R.m[1][axis], X_WG.R.m[2][axis]};
    Vec3<T> dc[4];
    rotate_derivative(q, best_c, dc);
    for (int c = 0; c < 3; ++c) J[r * ld + c_p + c] += s * g[c];
    for (int c = 0; c < 4; ++c) J[r * ld + c_p + 3 + c] += s * dot(g, dc[c]);
  }
}

// Self-collision: the bodies of one Panda that may touch each other. Left out (never touching,
// cuRobo's self_collision_ignore for the Panda): each body with the next ones in the chain that
// the joints and their limits keep apart, link0-link1, link0-link2, link1-link2..link4,
// link2-link3..link4, link3-link4, link3-link6, link4-link5..link7, link5-link6..fingers,
// link6-link7..fingers, link7-hand..fingers, hand-fingers, finger-finger. The partners of
// `body` among the bodies after it (bit j: body j), so every pair is listed once:
//   link0: link3..link7, hand, fingers; link1, link2: link5..link7, hand, fingers;
//   link3: link5, link7, hand, fingers; link4: hand, fingers; the others: none.
DGCS_HD constexpr int self_collision_partners(int body) {
  constexpr int kHandFingers = (1 << panda::kBodyHand) | (1 << panda::kBodyFingerLeft) | (1 << panda::kBodyFingerRight);
  switch (body) {
    case 0: return (1 << 3) | (1 << 4) | (1 << 5) | (1 << 6) | (1 << 7) | kHandFingers;
    case 1: case 2: return (1 << 5) | (1 << 6) | (1 << 7) | kHandFingers;
    case 3: return (1 << 5) | (1 << 7) | kHandFingers;
    case 4: return kHandFingers;
    default: return 0;
  }
}

// I, 1 row: margin - the distance of the nearest pair of spheres of one arm over the bodies
// self_collision_partners lists (the arm against itself).
template <class T, class Lanes = blocks::SerialLanes>
DGCS_HD void arm_self_row(const ArmGeom<T>& A, const panda::Kinematics<T>& k, T opening, T margin, T* f, T* J, int ld,
                          int c_r, int c_q, const Lanes& L = Lanes{}) {
  (void)ld;
  constexpr int N = panda::kNumSpheres;
  T dmin;
  int pmin;
  Vec3<T> ca, cb;
  const auto partners = [&](int sa) { return self_collision_partners(A.sphere_body[sa]); };
  detail::nearest_sphere_pair(A, k, opening, A, k, opening, kAllBodies, partners, L, dmin, pmin, ca, cb);
  f[0] = margin - dmin;
  if (!J || pmin < 0) return;
  detail::sphere_pair_jacobian(k, A.sphere_frame[pmin / N], ca, c_r, c_q, k, A.sphere_frame[pmin % N], cb, c_r, c_q, J);
}

// Hand and fingers (the bodies the table-top-plane row of link2-link7 leaves out) above the
// table top's plane: kHandBodies for arm_above_plane_row, with margin 0 (a finger may touch the
// table top's plane; above the table the table rows keep it 1 cm off the box). Beside the table
// this keeps the gripper out of the bases (discs standing up to that plane) and the floor.
constexpr int kHandBodies = (1 << panda::kBodyHand) | (1 << panda::kBodyFingerLeft) | (1 << panda::kBodyFingerRight);

// The base's disc (radius, at the base's x, y) outside the box's footprint (the table).
// The footprint is the box's x-y rectangle (the box is taken upright: its z axis vertical).
template <class T>
DGCS_HD void base_box_row(const T* r, T radius, const BoxGeom<T>& box, T margin, T* f, T* J, int ld, int c_r) {
  (void)ld;
  const Vec3<T> d{r[0] - box.X_WB.p.x, r[1] - box.X_WB.p.y, T(0)};
  // the footprint frame: the box's x axis projected on the plane
  Vec3<T> ex{box.X_WB.R.m[0][0], box.X_WB.R.m[1][0], T(0)};
  const T lx = norm(ex);
  ex = lx > T(0) ? T(1) / lx * ex : Vec3<T>{1, 0, 0};
  const Vec3<T> ey{-ex.y, ex.x, T(0)};
  const T u[2] = {dot(ex, d), dot(ey, d)};
  const T h[2] = {box.half_size.x, box.half_size.y};
  T s[2], q[2];
  for (int i = 0; i < 2; ++i) {
    s[i] = u[i] >= 0 ? T(1) : T(-1);
    q[i] = s[i] * u[i] - h[i];
  }
  T dist, g[2] = {0, 0};
  if (q[0] > 0 || q[1] > 0) {
    const T m0 = q[0] > 0 ? q[0] : T(0), m1 = q[1] > 0 ? q[1] : T(0);
    dist = std::sqrt(m0 * m0 + m1 * m1);
    g[0] = s[0] * m0 / dist;
    g[1] = s[1] * m1 / dist;
  } else {
    const int k = q[1] > q[0] ? 1 : 0;
    dist = q[k];
    g[k] = s[k];
  }
  f[0] = margin + radius - dist;
  if (!J) return;
  J[c_r + 0] -= g[0] * ex.x + g[1] * ey.x;
  J[c_r + 1] -= g[0] * ex.y + g[1] * ey.y;
}

// Two bases' discs apart.
template <class T>
DGCS_HD void base_base_row(const T* ra, const T* rb, T radius, T margin, T* f, T* J, int ld, int c_ra, int c_rb) {
  (void)ld;
  const T dx = ra[0] - rb[0], dy = ra[1] - rb[1];
  const T len = std::sqrt(dx * dx + dy * dy);
  f[0] = margin + 2 * radius - len;
  if (!J) return;
  const T nx = len > T(0) ? dx / len : T(1), ny = len > T(0) ? dy / len : T(0);
  if (c_ra >= 0) { J[c_ra] -= nx; J[c_ra + 1] -= ny; }
  if (c_rb >= 0) { J[c_rb] += nx; J[c_rb + 1] += ny; }
}

// Host helpers: an arm's geometry for a mount, an object's geometry from its full sides
// (core/src/mobile_rows.cpp; instantiated for float and double). make_object_geom: an axis is
// graspable when the side along it is at most kMaxOpening - opening_clearance and the other
// two sides exceed 2 finger_pad_half (as Pick-and-Place); the spheres as Pick-and-Place's (radius
// half the smallest side, a grid inset by it, spacing at most the radius, <= kMaxObjectSpheres).
template <class T>
ArmGeom<T> make_arm_geom(const Pose<T>& X_mount);
template <class T>
ObjectGeom<T> make_object_geom(const Vec3<T>& size, T opening_clearance, T finger_pad_half);

// The float copies of double geometries: every number rounded once, every decision (which axes
// are graspable, how many spheres) the double one's, so that float and double agree at the
// boundaries (a side of exactly kMaxOpening - opening_clearance is graspable in both).
ArmGeom<float> to_float(const ArmGeom<double>& A);
ObjectGeom<float> to_float(const ObjectGeom<double>& O);
Pose<float> to_float(const Pose<double>& X);
BoxGeom<float> to_float(const BoxGeom<double>& b);

// Drops closing along the object's z axis when x or y fits: at the pick (the object resting
// upright on the table) one finger would be under the object, and the tasks' mode lists leave
// such grasps out. Kept in the problem, grasp_axis switches to z where the TCP's y crosses the
// 45-degree line between y and z, and Ipopt stalls there (docs/assembly.md). Applied by both
// two-robot problem builders to the double geometry (the float one copies it).
template <class T>
inline void drop_z_closing(ObjectGeom<T>& O) {
  if (O.graspable[0] || O.graspable[1]) O.graspable[2] = 0;
}

// Refuses (throws dgcs::Error naming the scene field) the scenes the two-robot models would
// silently mis-handle (host only; `task` prefixes the message): a table not centred at the
// origin in x, y or rotated (the bounds, the seeds and the base rows assume it); an object not
// resting upright on the table top at its initial pose (the picks, their collision rows and the
// mode lists assume it); a robot whose base height (robots[i].base z, link0's mount) is not the
// table top's height (arm_above_base_plane keeps the arms above the table top's plane, which is
// the bases' top only then). Tolerance: 1e-9 m, 1e-9 on rotation-matrix entries.
void check_two_robot_scene(const Scene& scene, const char* task);

// The box a mobile base may move in (host only): the problems' bounds on a base variable
// (x, y, yaw) are the scene's nominal base pose +- xy in world x and in world y and +- yaw in
// yaw (docs/handover.md, "The base box"). Sampled scenes' nominal bases face +-x from a long
// edge, so world x is across the table's edge and world y along it.
constexpr double kBaseBoxXY = 0.30;                   // [m]
constexpr double kBaseBoxYaw = 3.141592653589793 / 6; // [rad], 30 degrees
// The nominal base of a robot placement as (x, y, yaw): yaw = atan2(R[1][0], R[0][0]) of its
// rotation, in (-pi, pi].
void nominal_base_se2(const PoseWxyz& base, double out[3]);
// The bounds of one base variable around `nominal` (x, y, yaw). Throws dgcs::Error naming
// `what` (e.g. "handover options: base_box_xy") unless 0 < xy and 0 < yaw <= pi, both finite.
void base_box_bounds(const double nominal[3], double xy, double yaw, double lower[3], double upper[3],
                     const char* what_xy, const char* what_yaw);
// `yaw` shifted by a multiple of 2 pi into [centre - pi, centre + pi) (a base's heading is
// periodic; the seeders use it so that a seed's yaw lands inside the yaw bounds when some
// equivalent heading does).
double wrap_yaw_near(double yaw, double centre);

// Whether any axis of an object geometry fits the gripper.
template <class T>
inline bool any_graspable(const ObjectGeom<T>& O) {
  return O.graspable[0] || O.graspable[1] || O.graspable[2];
}

}  // namespace dgcs::mobile
