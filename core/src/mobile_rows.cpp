// Host helpers of the two-robot rows (mobile_rows.h): an arm's geometry, an object's geometry.
#include "dgcs/problem/mobile_rows.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "dgcs/error.h"
#include "dgcs/scene.h"

namespace dgcs::mobile {

template <class T>
ArmGeom<T> make_arm_geom(const Pose<T>& X_mount) {
  ArmGeom<T> A;
  A.X_mount = X_mount;
  for (int s = 0; s < panda::kNumSpheres; ++s) {
    const panda::Sphere& sp = panda::kSpheres[s];
    A.sphere_body[s] = sp.body;
    A.sphere_frame[s] = sp.frame;
    A.sphere_c[s] = {T(sp.c[0]), T(sp.c[1]), T(sp.c[2])};
    A.sphere_r[s] = T(sp.radius);
    A.sphere_finger[s] = sp.finger;
  }
  for (int b = 0; b <= panda::kNumBodies; ++b) {
    int begin, end;
    panda::body_spheres(b, begin, end);
    A.body_begin[b] = b == panda::kNumBodies ? panda::kNumSpheres : begin;
  }
  return A;
}

template <class T>
ObjectGeom<T> make_object_geom(const Vec3<T>& size, T opening_clearance, T finger_pad_half) {
  ObjectGeom<T> O;
  // computed in double so that the float geometry is the double one rounded
  const double sz[3] = {double(size.x), double(size.y), double(size.z)};
  const double clearance = double(opening_clearance), inset = double(finger_pad_half);
  for (int k = 0; k < 3; ++k) {
    O.half[k] = T(sz[k] / 2);
    O.graspable[k] = sz[k] <= panda::kMaxOpening - clearance && std::min(sz[(k + 1) % 3], sz[(k + 2) % 3]) > 2 * inset;
  }
  const double h[3] = {sz[0] / 2, sz[1] / 2, sz[2] / 2};
  const double r = std::min({h[0], h[1], h[2]});
  int n[3];
  for (int k = 0; k < 3; ++k) n[k] = r > 0 ? 1 + int(std::ceil((2 * (h[k] - r)) / r - 1e-9)) : 1;
  while (n[0] * n[1] * n[2] > kMaxObjectSpheres) {
    int kmax = 0;
    for (int k = 1; k < 3; ++k)
      if (n[k] > n[kmax]) kmax = k;
    --n[kmax];
  }
  O.sphere_r = T(r);
  O.n_spheres = 0;
  for (int i = 0; i < n[0]; ++i)
    for (int j = 0; j < n[1]; ++j)
      for (int l = 0; l < n[2]; ++l) {
        const int idx[3] = {i, j, l};
        Vec3<T> c;
        for (int k = 0; k < 3; ++k)
          c[k] = T(n[k] == 1 ? 0.0 : -(h[k] - r) + 2 * (h[k] - r) * idx[k] / (n[k] - 1));
        O.sphere_c[O.n_spheres++] = c;
      }
  return O;
}

namespace {
Vec3<float> to_float3(const Vec3<double>& v) { return {float(v.x), float(v.y), float(v.z)}; }
}  // namespace

Pose<float> to_float(const Pose<double>& X) {
  Pose<float> Y;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Y.R.m[i][j] = float(X.R.m[i][j]);
  Y.p = to_float3(X.p);
  return Y;
}

BoxGeom<float> to_float(const BoxGeom<double>& b) { return {to_float(b.X_WB), to_float3(b.half_size)}; }

ArmGeom<float> to_float(const ArmGeom<double>& A) {
  ArmGeom<float> F;
  F.X_mount = to_float(A.X_mount);
  for (int s = 0; s < panda::kNumSpheres; ++s) {
    F.sphere_body[s] = A.sphere_body[s];
    F.sphere_frame[s] = A.sphere_frame[s];
    F.sphere_c[s] = to_float3(A.sphere_c[s]);
    F.sphere_r[s] = float(A.sphere_r[s]);
    F.sphere_finger[s] = A.sphere_finger[s];
  }
  for (int b = 0; b <= panda::kNumBodies; ++b) F.body_begin[b] = A.body_begin[b];
  return F;
}

ObjectGeom<float> to_float(const ObjectGeom<double>& O) {
  ObjectGeom<float> F;
  F.half = to_float3(O.half);
  for (int k = 0; k < 3; ++k) F.graspable[k] = O.graspable[k];
  F.n_spheres = O.n_spheres;
  for (int s = 0; s < O.n_spheres; ++s) F.sphere_c[s] = to_float3(O.sphere_c[s]);
  F.sphere_r = float(O.sphere_r);
  return F;
}

void check_two_robot_scene(const Scene& scene, const char* task) {
  constexpr double kTol = 1e-9;
  auto num = [](double v) {
    std::ostringstream s;
    s.precision(9);
    s << v;
    return s.str();
  };
  const std::string t = task;
  const Box& table = scene.table;
  if (!(std::abs(table.pose.position.x) <= kTol && std::abs(table.pose.position.y) <= kTol))
    throw Error(t + ": scene.table.pose.position must be at the origin in x and y (it is (" + num(table.pose.position.x) +
                ", " + num(table.pose.position.y) + ")): the bounds, the seeds and the bases' rows assume a table centred "
                "at the origin");
  const Mat3d Rt = table.pose.to_pose().R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (!(std::abs(Rt.m[i][j] - (i == j ? 1.0 : 0.0)) <= kTol))
        throw Error(t + ": scene.table.pose.quat_wxyz must be the identity (the table may not be rotated)");
  const double top = table.pose.position.z + table.size.z / 2;
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const Box& o = scene.objects[i];
    const std::string field = "scene.objects[" + std::to_string(i) + "] ('" + o.name + "')";
    const Mat3d R = o.pose.to_pose().R;
    if (!(R.m[2][2] >= 1 - kTol))
      throw Error(t + ": " + field + ".pose.quat_wxyz must turn the object about the vertical only (it must stand "
                  "upright on the table at its initial pose)");
    const double bottom = o.pose.position.z - o.size.z / 2;
    if (!(std::abs(bottom - top) <= kTol))
      throw Error(t + ": " + field + ".pose.position.z must be the table top's height + size.z / 2 = " +
                  num(top + o.size.z / 2) + " (the object rests on the table top at its initial pose), it is " +
                  num(o.pose.position.z));
  }
  for (size_t i = 0; i < scene.robots.size(); ++i) {
    const RobotPlacement& r = scene.robots[i];
    if (!(std::abs(r.base.position.z - top) <= kTol))
      throw Error(t + ": scene.robots[" + std::to_string(i) + "] ('" + r.name + "').base.position.z (link0's mount "
                  "height) must be the table top's height " + num(top) + ", it is " + num(r.base.position.z) +
                  " (the mobile base's top is the table top's plane)");
  }
}

template ArmGeom<double> make_arm_geom<double>(const Pose<double>&);
template ArmGeom<float> make_arm_geom<float>(const Pose<float>&);
template ObjectGeom<double> make_object_geom<double>(const Vec3<double>&, double, double);
template ObjectGeom<float> make_object_geom<float>(const Vec3<float>&, float, float);

void nominal_base_se2(const PoseWxyz& base, double out[3]) {
  const Mat3d R = base.to_pose().R;
  out[0] = base.position.x;
  out[1] = base.position.y;
  out[2] = std::atan2(R.m[1][0], R.m[0][0]);
}

void base_box_bounds(const double nominal[3], double xy, double yaw, double lower[3], double upper[3],
                     const char* what_xy, const char* what_yaw) {
  constexpr double kPi = 3.141592653589793;
  if (!(std::isfinite(xy) && xy > 0))
    throw Error(std::string(what_xy) + " must be a positive number of metres, it is " + std::to_string(xy));
  if (!(std::isfinite(yaw) && yaw > 0 && yaw <= kPi))
    throw Error(std::string(what_yaw) + " must be in (0, pi] radians, it is " + std::to_string(yaw));
  for (int i = 0; i < 3; ++i) {
    const double h = i < 2 ? xy : yaw;
    lower[i] = nominal[i] - h;
    upper[i] = nominal[i] + h;
  }
}

double wrap_yaw_near(double yaw, double centre) {
  constexpr double kTwoPi = 2 * 3.141592653589793;
  if (!std::isfinite(yaw) || !std::isfinite(centre)) return yaw;
  return yaw - kTwoPi * std::floor((yaw - centre) / kTwoPi + 0.5);
}

}  // namespace dgcs::mobile
