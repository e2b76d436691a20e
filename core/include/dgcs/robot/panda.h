// The Franka Emika Panda: kinematics from Franka's published Denavit-Hartenberg table (Craig's
// modified convention), joint limits, the hand and its TCP, an optional mobile base (x, y, yaw)
// under the arm, and the Jacobian of points and orientations. Header-only, host and device.
//
// Frames (index: name): 0 link0 (the arm's base), 1..7 link1..link7 (frame i rotates with joint
// i, its z axis is joint i's axis), 8 flange (link8), 9 hand (flange rotated -pi/4 about z),
// 10 tcp (hand translated 0.1034 m along z: between the fingertips).
// Degrees of freedom: with a mobile base, dofs 0..2 are (x, y, yaw) of the base in the world
// plane, then the 7 arm joints; without, the 7 arm joints only.
#pragma once

#include "dgcs/math/se3.h"

namespace dgcs::panda {

constexpr int kArmDof = 7;
constexpr int kBaseDof = 3;
constexpr int kMaxDof = kArmDof + kBaseDof;
constexpr int kNumFrames = 11;
enum FrameIndex { kLink0 = 0, kLink7 = 7, kFlange = 8, kHand = 9, kTcp = 10 };

constexpr double kPi = 3.14159265358979323846;

// Craig's convention: T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i).
struct DHRow {
  double a, d, alpha;
};
// Row i (0-based: joint i + 1). A function rather than an array so device code can read it.
DGCS_HD DHRow dh_row(int i) {
  switch (i) {
    case 0: return {0.0, 0.333, 0.0};
    case 1: return {0.0, 0.0, -kPi / 2};
    case 2: return {0.0, 0.316, kPi / 2};
    case 3: return {0.0825, 0.0, kPi / 2};
    case 4: return {-0.0825, 0.384, -kPi / 2};
    case 5: return {0.0, 0.0, kPi / 2};
    default: return {0.088, 0.0, kPi / 2};
  }
}
// The trigonometry of the kinematics' constant angles, as T: cos and sin of a DH row's alpha
// (0 or +-pi/2) and of alpha / 2, and of the hand's yaw and half of it, with T(angle) and
// T(angle) / 2 rounded as the kinematics rounds them: the values std::cos and std::sin give for
// those arguments (glibc's, correctly rounded; hex literals), so the kinematics makes no sin or cos
// call for a constant (it made 4 of its 8 a joint before: ~half of its calls; the CPU's bits stay,
// PhysicsRows and the dataset hashes check them; a GPU's libm differed in the last bit, now it
// takes these). alpha_trig(0) is exact (1, 0).
template <class T>
struct ConstTrig {
  T c, s, ch, sh;  // cos a, sin a, cos(a / 2), sin(a / 2)
};
template <class T>
DGCS_HD ConstTrig<T> alpha_trig(double alpha);
template <>
DGCS_HD ConstTrig<double> alpha_trig<double>(double alpha) {
  if (alpha == 0) return {1, 0, 1, 0};
  const double c = 0x1.1a62633145c07p-54, ch = 0x1.6a09e667f3bcdp-1, sh = 0x1.6a09e667f3bccp-1;
  return alpha > 0 ? ConstTrig<double>{c, 1, ch, sh} : ConstTrig<double>{c, -1, ch, -sh};
}
template <>
DGCS_HD ConstTrig<float> alpha_trig<float>(double alpha) {
  if (alpha == 0) return {1, 0, 1, 0};
  const float c = -0x1.777a5cp-25f, ch = 0x1.6a09e6p-1f, sh = 0x1.6a09e6p-1f;
  return alpha > 0 ? ConstTrig<float>{c, 1, ch, sh} : ConstTrig<float>{c, -1, ch, -sh};
}
template <class T>
DGCS_HD ConstTrig<T> hand_yaw_trig();
template <>
DGCS_HD ConstTrig<double> hand_yaw_trig<double>() {
  return {0x1.6a09e667f3bcdp-1, -0x1.6a09e667f3bccp-1, 0x1.d906bcf328d46p-1, -0x1.87de2a6aea963p-2};
}
template <>
DGCS_HD ConstTrig<float> hand_yaw_trig<float>() {
  return {0x1.6a09e6p-1f, -0x1.6a09e6p-1f, 0x1.d906bcp-1f, -0x1.87de2cp-2f};
}

constexpr double kFlangeD = 0.107;      // link7 -> flange along z
constexpr double kHandYaw = -kPi / 4;   // flange -> hand about z
constexpr double kTcpOffset = 0.1034;   // hand -> tcp along z
constexpr double kFingerBase = 0.0584;  // hand -> finger joints along z
constexpr double kMaxOpening = 0.08;    // the fingers' largest distance (both together)

constexpr double kJointLower[kArmDof] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
constexpr double kJointUpper[kArmDof] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};

// The "ready" configuration.
constexpr double kReady[kArmDof] = {0.0, -kPi / 4, 0.0, -3 * kPi / 4, 0.0, kPi / 2, kPi / 4};

// World poses of every frame, and what the Jacobian needs: each dof's axis and a point on it
// in the world frame.
template <class T>
struct Kinematics {
  Pose<T> X_W[kNumFrames];
  Quat<T> quat_W[kNumFrames];  // the same rotations as unit quaternions, continuous in q
  Vec3<T> axis_W[kMaxDof] = {};  // dof axis (revolute: rotation axis; prismatic: direction)
  Vec3<T> origin_W[kMaxDof] = {};  // a point on a revolute axis (unused for prismatic dofs)
  int n_base = 0;              // 0 or kBaseDof
  DGCS_HD int n_dof() const { return n_base + kArmDof; }
  DGCS_HD bool revolute(int dof) const { return dof >= n_base || dof == 2; }
  // Whether `dof` moves `frame`: base dofs move every frame; arm joint j (1-based) frames >= j.
  DGCS_HD bool moves(int dof, int frame) const { return dof < n_base || frame >= dof - n_base + 1; }
};

// Forward kinematics. q: 7 arm joints. base: nullptr for a fixed base at X_W_link0, else the
// mobile base (x, y, yaw) and X_W_link0 is read as the mount X_B_link0 on the planar base
// frame B = Trans(x, y, 0) RotZ(yaw).
template <class T>
DGCS_HD void forward_kinematics(const T* q, const T* base, const Pose<T>& X_mount, Kinematics<T>& k) {
  Pose<T> X = X_mount;
  Quat<T> qX = to_quat(X_mount.R);
  if (base) {
    k.n_base = kBaseDof;
    const Mat3<T> Rz = rot_z(base[2]);
    const Quat<T> qz = quat_from_yaw(base[2]);
    const Vec3<T> pB{base[0], base[1], T(0)};
    X = Pose<T>{Rz, pB} * X_mount;
    qX = qz * qX;
    k.axis_W[0] = {1, 0, 0};
    k.axis_W[1] = {0, 1, 0};
    k.axis_W[2] = {0, 0, 1};
    k.origin_W[0] = k.origin_W[1] = k.origin_W[2] = pB;
  } else {
    k.n_base = 0;
  }
  k.X_W[0] = X;
  k.quat_W[0] = qX;
  for (int i = 0; i < kArmDof; ++i) {
    const DHRow r = dh_row(i);
    const ConstTrig<T> ta = alpha_trig<T>(r.alpha);  // rot_x(alpha), quat_axis_angle(x, alpha)
    const Mat3<T> Rx{{{1, 0, 0}, {0, ta.c, -ta.s}, {0, ta.s, ta.c}}};
    const Vec3<T> ex{1, 0, 0};
    const Quat<T> qa{ta.ch, ta.sh * ex.x, ta.sh * ex.y, ta.sh * ex.z};
    const Mat3<T> Rz = rot_z(q[i]);
    const Vec3<T> p = X.p + T(r.a) * X.R.col(0);
    const Mat3<T> R = X.R * Rx * Rz;
    const Quat<T> qq = qX * qa * quat_axis_angle(Vec3<T>{0, 0, 1}, q[i]);
    X = Pose<T>{R, p + T(r.d) * R.col(2)};
    qX = qq;
    k.X_W[i + 1] = X;
    k.quat_W[i + 1] = qX;
    k.axis_W[k.n_base + i] = R.col(2);
    k.origin_W[k.n_base + i] = p;  // the joint axis passes through the frame before TransZ(d)
  }
  // flange, hand, tcp
  X = Pose<T>{X.R, X.p + T(kFlangeD) * X.R.col(2)};
  k.X_W[kFlange] = X;
  k.quat_W[kFlange] = qX;
  const ConstTrig<T> ty = hand_yaw_trig<T>();  // quat_from_yaw(kHandYaw), rot_z(kHandYaw)
  const Quat<T> q_hand = qX * Quat<T>{ty.ch, 0, 0, ty.sh};
  X = Pose<T>{X.R * Mat3<T>{{{ty.c, -ty.s, 0}, {ty.s, ty.c, 0}, {0, 0, 1}}}, X.p};
  k.X_W[kHand] = X;
  k.quat_W[kHand] = q_hand;
  k.X_W[kTcp] = Pose<T>{X.R, X.p + T(kTcpOffset) * X.R.col(2)};
  k.quat_W[kTcp] = q_hand;
}

// Columns of the Jacobian of a world point c attached to `frame`: cols[dof] = dc/dq_dof.
template <class T>
DGCS_HD void point_jacobian(const Kinematics<T>& k, int frame, Vec3<T> c_W, Vec3<T>* cols) {
  for (int d = 0; d < k.n_dof(); ++d) {
    if (!k.moves(d, frame)) {
      cols[d] = {0, 0, 0};
    } else if (k.revolute(d)) {
      cols[d] = cross(k.axis_W[d], c_W - k.origin_W[d]);
    } else {
      cols[d] = k.axis_W[d];
    }
  }
}

// Angular-velocity columns of `frame`'s orientation: w[dof] = d(omega)/dq_dof (world frame).
template <class T>
DGCS_HD void rotation_jacobian(const Kinematics<T>& k, int frame, Vec3<T>* w) {
  for (int d = 0; d < k.n_dof(); ++d) w[d] = (k.moves(d, frame) && k.revolute(d)) ? k.axis_W[d] : Vec3<T>{0, 0, 0};
}

// ---- Collision geometry -------------------------------------------------------------------
// Spheres per body (numbers from cuRobo's published Panda sphere set, in the link frames;
// the fingers' are given in the hand frame with the finger joint at 0 and shifted by half the
// opening along +y (left) or -y (right)).
enum Body { kBodyLink0 = 0, kBodyLink7 = 7, kBodyHand = 8, kBodyFingerLeft = 9, kBodyFingerRight = 10, kNumBodies = 11 };

struct Sphere {
  int body;         // Body
  int frame;        // the frame its centre is given in
  double c[3];      // centre in that frame
  double radius;
  int finger;       // 0 rigid; +1 left finger, -1 right finger (centre += finger * opening/2 * y)
};

constexpr Sphere kSpheres[] = {
    {0, 0, {0.0, 0.0, 0.085}, 0.03, 0},      {0, 0, {-0.1, 0.0, 0.085}, 0.03, 0},
    {1, 1, {0.0, -0.08, 0.0}, 0.055, 0},     {1, 1, {0.0, -0.03, 0.0}, 0.06, 0},
    {1, 1, {0.0, 0.0, -0.12}, 0.06, 0},      {1, 1, {0.0, 0.0, -0.17}, 0.06, 0},
    {2, 2, {0.0, 0.0, 0.03}, 0.055, 0},      {2, 2, {0.0, 0.0, 0.08}, 0.055, 0},
    {2, 2, {0.0, -0.12, 0.0}, 0.055, 0},     {2, 2, {0.0, -0.17, 0.0}, 0.055, 0},
    {3, 3, {0.0, 0.0, -0.06}, 0.05, 0},      {3, 3, {0.0, 0.0, -0.1}, 0.06, 0},
    {3, 3, {0.08, 0.06, 0.0}, 0.052, 0},     {3, 3, {0.08, 0.02, 0.0}, 0.052, 0},
    {4, 4, {0.0, 0.0, 0.02}, 0.052, 0},      {4, 4, {0.0, 0.0, 0.06}, 0.052, 0},
    {4, 4, {-0.08, 0.095, 0.0}, 0.055, 0},   {4, 4, {-0.08, 0.06, 0.0}, 0.052, 0},
    {5, 5, {0.0, 0.03, 0.0}, 0.05, 0},       {5, 5, {0.0, 0.082, 0.0}, 0.05, 0},
    {5, 5, {0.0, 0.0, -0.22}, 0.05, 0},      {5, 5, {0.0, 0.052, -0.18}, 0.04, 0},
    {5, 5, {0.01, 0.08, -0.14}, 0.022, 0},   {5, 5, {0.01, 0.085, -0.11}, 0.022, 0},
    {5, 5, {0.01, 0.09, -0.08}, 0.022, 0},   {5, 5, {0.01, 0.095, -0.05}, 0.022, 0},
    {5, 5, {-0.01, 0.08, -0.14}, 0.022, 0},  {5, 5, {-0.01, 0.085, -0.11}, 0.022, 0},
    {5, 5, {-0.01, 0.09, -0.08}, 0.022, 0},  {5, 5, {-0.01, 0.095, -0.05}, 0.022, 0},
    {5, 5, {0.0, -0.009, 0.0}, 0.05, 0},     {6, 6, {0.085, 0.035, 0.0}, 0.045, 0},
    {6, 6, {0.085, 0.0, 0.0}, 0.045, 0},     {6, 6, {0.085, -0.015, 0.0}, 0.045, 0},
    {7, 7, {0.0, 0.0, 0.07}, 0.045, 0},      {7, 7, {0.02, 0.04, 0.08}, 0.024, 0},
    {7, 7, {0.04, 0.02, 0.08}, 0.024, 0},    {7, 7, {0.04, 0.06, 0.085}, 0.02, 0},
    {7, 7, {0.06, 0.04, 0.085}, 0.02, 0},    {8, 9, {0.0, -0.075, 0.01}, 0.023, 0},
    {8, 9, {0.0, -0.045, 0.01}, 0.023, 0},   {8, 9, {0.0, -0.015, 0.01}, 0.023, 0},
    {8, 9, {0.0, 0.015, 0.01}, 0.023, 0},    {8, 9, {0.0, 0.045, 0.01}, 0.023, 0},
    {8, 9, {0.0, 0.075, 0.01}, 0.023, 0},    {8, 9, {0.0, -0.08, 0.03}, 0.022, 0},
    {8, 9, {0.0, -0.045, 0.03}, 0.022, 0},   {8, 9, {0.0, -0.015, 0.03}, 0.022, 0},
    {8, 9, {0.0, 0.015, 0.03}, 0.022, 0},    {8, 9, {0.0, 0.045, 0.03}, 0.022, 0},
    {8, 9, {0.0, 0.08, 0.03}, 0.022, 0},     {8, 9, {0.0, -0.08, 0.045}, 0.022, 0},
    {8, 9, {0.0, -0.045, 0.045}, 0.022, 0},  {8, 9, {0.0, -0.015, 0.045}, 0.022, 0},
    {8, 9, {0.0, 0.015, 0.045}, 0.022, 0},   {8, 9, {0.0, 0.045, 0.045}, 0.022, 0},
    {8, 9, {0.0, 0.08, 0.045}, 0.022, 0},
    {9, 9, {0.0, 0.01, kFingerBase + 0.043}, 0.011, 1},   {9, 9, {0.0, 0.02, kFingerBase + 0.015}, 0.011, 1},
    {10, 9, {0.0, -0.01, kFingerBase + 0.043}, 0.011, -1}, {10, 9, {0.0, -0.02, kFingerBase + 0.015}, 0.011, -1},
};
constexpr int kNumSpheres = int(sizeof(kSpheres) / sizeof(kSpheres[0]));
// Stored body by body: a scan over the sphere indices visits the bodies in order (the collision
// rows of mobile_rows.h rely on it).
constexpr bool spheres_by_body() {
  for (int i = 1; i < kNumSpheres; ++i)
    if (kSpheres[i].body < kSpheres[i - 1].body) return false;
  return true;
}
static_assert(spheres_by_body(), "kSpheres must be sorted by body");

// A sphere's centre in its frame for a given finger opening (the distance between the fingers).
template <class T>
inline Vec3<T> sphere_center_local(const Sphere& s, T opening) {
  return {T(s.c[0]), T(s.c[1]) + T(s.finger) * opening / 2, T(s.c[2])};
}

// The sphere index range [begin, end) of one body (spheres are stored body by body). Host only:
// device code reads the sphere table from the problem's parameters.
inline void body_spheres(int body, int& begin, int& end) {
  begin = 0;
  while (begin < kNumSpheres && kSpheres[begin].body < body) ++begin;
  end = begin;
  while (end < kNumSpheres && kSpheres[end].body == body) ++end;
}

}  // namespace dgcs::panda
