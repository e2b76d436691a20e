// Small rigid-body math shared by host and device code (header-only, no dependencies).
// Conventions: quaternions are w-first (Quat{w, x, y, z}); rotation matrices act on column
// vectors; a pose X_AB maps points of frame B into frame A: p_A = X_AB * p_B.
#pragma once

#include <cmath>

#if defined(__CUDACC__)
#define DGCS_HD __host__ __device__ __forceinline__
#else
#define DGCS_HD inline
#endif

namespace dgcs {

template <class T>
struct Vec3 {
  T x, y, z;
  DGCS_HD T operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  DGCS_HD T& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
};

template <class T> DGCS_HD Vec3<T> operator+(Vec3<T> a, Vec3<T> b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
template <class T> DGCS_HD Vec3<T> operator-(Vec3<T> a, Vec3<T> b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
template <class T> DGCS_HD Vec3<T> operator-(Vec3<T> a) { return {-a.x, -a.y, -a.z}; }
template <class T> DGCS_HD Vec3<T> operator*(T s, Vec3<T> a) { return {s * a.x, s * a.y, s * a.z}; }
template <class T> DGCS_HD T dot(Vec3<T> a, Vec3<T> b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
template <class T> DGCS_HD Vec3<T> cross(Vec3<T> a, Vec3<T> b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class T> DGCS_HD T norm(Vec3<T> a) { return std::sqrt(dot(a, a)); }

// Row-major 3x3 matrix.
template <class T>
struct Mat3 {
  T m[3][3];
  DGCS_HD static Mat3 identity() { return {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}; }
  DGCS_HD Vec3<T> col(int j) const { return {m[0][j], m[1][j], m[2][j]}; }
};

template <class T> DGCS_HD Vec3<T> operator*(const Mat3<T>& R, Vec3<T> v) {
  return {R.m[0][0] * v.x + R.m[0][1] * v.y + R.m[0][2] * v.z,
          R.m[1][0] * v.x + R.m[1][1] * v.y + R.m[1][2] * v.z,
          R.m[2][0] * v.x + R.m[2][1] * v.y + R.m[2][2] * v.z};
}
template <class T> DGCS_HD Mat3<T> operator*(const Mat3<T>& A, const Mat3<T>& B) {
  Mat3<T> C;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) C.m[i][j] = A.m[i][0] * B.m[0][j] + A.m[i][1] * B.m[1][j] + A.m[i][2] * B.m[2][j];
  return C;
}
template <class T> DGCS_HD Mat3<T> transpose(const Mat3<T>& A) {
  Mat3<T> C;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) C.m[i][j] = A.m[j][i];
  return C;
}
// R^T v without forming R^T.
template <class T> DGCS_HD Vec3<T> mul_transpose(const Mat3<T>& R, Vec3<T> v) {
  return {R.m[0][0] * v.x + R.m[1][0] * v.y + R.m[2][0] * v.z,
          R.m[0][1] * v.x + R.m[1][1] * v.y + R.m[2][1] * v.z,
          R.m[0][2] * v.x + R.m[1][2] * v.y + R.m[2][2] * v.z};
}

template <class T> DGCS_HD Mat3<T> rot_x(T a) {
  T c = std::cos(a), s = std::sin(a);
  return {{{1, 0, 0}, {0, c, -s}, {0, s, c}}};
}
template <class T> DGCS_HD Mat3<T> rot_z(T a) {
  T c = std::cos(a), s = std::sin(a);
  return {{{c, -s, 0}, {s, c, 0}, {0, 0, 1}}};
}

// Quaternion, w first. Unit quaternions represent rotations; q and -q the same one.
template <class T>
struct Quat {
  T w, x, y, z;
  DGCS_HD static Quat identity() { return {1, 0, 0, 0}; }
  DGCS_HD Vec3<T> vec() const { return {x, y, z}; }
};

template <class T> DGCS_HD Quat<T> operator*(Quat<T> a, Quat<T> b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
template <class T> DGCS_HD Quat<T> conj(Quat<T> q) { return {q.w, -q.x, -q.y, -q.z}; }
template <class T> DGCS_HD T norm2(Quat<T> q) { return q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z; }
template <class T> DGCS_HD Quat<T> normalized(Quat<T> q) {
  T s = T(1) / std::sqrt(norm2(q));
  return {q.w * s, q.x * s, q.y * s, q.z * s};
}
template <class T> DGCS_HD Quat<T> quat_axis_angle(Vec3<T> unit_axis, T angle) {
  T s = std::sin(angle / 2);
  return {std::cos(angle / 2), s * unit_axis.x, s * unit_axis.y, s * unit_axis.z};
}
// The angle 2 pi k away from a that is nearest mid, in [mid - pi, mid + pi]: how a yaw is compared
// with bounds around mid (wrap_seed_yaws, the bound rows of ProblemBatch on the CPU and the GPU).
template <class T> DGCS_HD T angle_nearest(T a, T mid) { return mid + std::remainder(a - mid, T(6.283185307179586476925)); }
template <class T> DGCS_HD Quat<T> quat_from_yaw(T yaw) { return {std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)}; }

// Rotation matrix of a quaternion, valid for unit q (the polynomial form: exact derivatives
// with respect to the four components are used by the constraint Jacobians).
template <class T> DGCS_HD Mat3<T> to_matrix(Quat<T> q) {
  const T w = q.w, x = q.x, y = q.y, z = q.z;
  return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
           {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
           {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

// d(to_matrix(q) v)/dq for the four components (w, x, y, z): out[k] = d(R v)/dq_k.
template <class T> DGCS_HD void rotate_derivative(Quat<T> q, Vec3<T> v, Vec3<T> out[4]) {
  const T w = q.w, x = q.x, y = q.y, z = q.z;
  // R v = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z).
  const Vec3<T> u{x, y, z};
  const Vec3<T> uxv = cross(u, v);
  out[0] = T(2) * uxv;  // d/dw
  // d/du_i of 2 w (u x v) = 2 w (e_i x v); of 2 u x (u x v) = 2 (e_i x (u x v) + u x (e_i x v)).
  for (int i = 0; i < 3; ++i) {
    Vec3<T> e{T(i == 0), T(i == 1), T(i == 2)};
    Vec3<T> exv = cross(e, v);
    out[i + 1] = T(2) * w * exv + T(2) * (cross(e, uxv) + cross(u, exv));
  }
}

// Quaternion of a rotation matrix (Shepperd's method; w >= 0 where possible).
template <class T> DGCS_HD Quat<T> to_quat(const Mat3<T>& R) {
  const T tr = R.m[0][0] + R.m[1][1] + R.m[2][2];
  Quat<T> q;
  if (tr > 0) {
    T s = std::sqrt(tr + 1) * 2;
    q = {s / 4, (R.m[2][1] - R.m[1][2]) / s, (R.m[0][2] - R.m[2][0]) / s, (R.m[1][0] - R.m[0][1]) / s};
  } else if (R.m[0][0] > R.m[1][1] && R.m[0][0] > R.m[2][2]) {
    T s = std::sqrt(1 + R.m[0][0] - R.m[1][1] - R.m[2][2]) * 2;
    q = {(R.m[2][1] - R.m[1][2]) / s, s / 4, (R.m[0][1] + R.m[1][0]) / s, (R.m[0][2] + R.m[2][0]) / s};
  } else if (R.m[1][1] > R.m[2][2]) {
    T s = std::sqrt(1 + R.m[1][1] - R.m[0][0] - R.m[2][2]) * 2;
    q = {(R.m[0][2] - R.m[2][0]) / s, (R.m[0][1] + R.m[1][0]) / s, s / 4, (R.m[1][2] + R.m[2][1]) / s};
  } else {
    T s = std::sqrt(1 + R.m[2][2] - R.m[0][0] - R.m[1][1]) * 2;
    q = {(R.m[1][0] - R.m[0][1]) / s, (R.m[0][2] + R.m[2][0]) / s, (R.m[1][2] + R.m[2][1]) / s, s / 4};
  }
  if (q.w < 0) q = {-q.w, -q.x, -q.y, -q.z};
  return q;
}

// Rigid transform X_AB: rotation R (B's axes in A) and translation p (B's origin in A).
template <class T>
struct Pose {
  Mat3<T> R;
  Vec3<T> p;
  DGCS_HD static Pose identity() { return {Mat3<T>::identity(), {0, 0, 0}}; }
  DGCS_HD Vec3<T> operator*(Vec3<T> v) const { return R * v + p; }
};
template <class T> DGCS_HD Pose<T> operator*(const Pose<T>& A, const Pose<T>& B) { return {A.R * B.R, A.R * B.p + A.p}; }
template <class T> DGCS_HD Pose<T> inverse(const Pose<T>& X) {
  Mat3<T> Rt = transpose(X.R);
  return {Rt, -(Rt * X.p)};
}
template <class T> DGCS_HD Pose<T> pose_from(Vec3<T> p, Quat<T> q) { return {to_matrix(q), p}; }

using Vec3d = Vec3<double>;
using Mat3d = Mat3<double>;
using Quatd = Quat<double>;
using Posed = Pose<double>;

}  // namespace dgcs
