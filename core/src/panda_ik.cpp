#include "dgcs/robot/panda_ik.h"

#include <algorithm>
#include <cmath>

#include "dgcs/robot/panda.h"

namespace dgcs::panda {

namespace {

// Solves the 6x6 system A y = b (A symmetric positive definite) by Cholesky; false if singular.
bool solve6(double A[6][6], double b[6], double y[6]) {
  double L[6][6] = {};
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j <= i; ++j) {
      double s = A[i][j];
      for (int k = 0; k < j; ++k) s -= L[i][k] * L[j][k];
      if (i == j) {
        if (s <= 0) return false;
        L[i][i] = std::sqrt(s);
      } else {
        L[i][j] = s / L[j][j];
      }
    }
  double z[6];
  for (int i = 0; i < 6; ++i) {
    double s = b[i];
    for (int k = 0; k < i; ++k) s -= L[i][k] * z[k];
    z[i] = s / L[i][i];
  }
  for (int i = 5; i >= 0; --i) {
    double s = z[i];
    for (int k = i + 1; k < 6; ++k) s -= L[k][i] * y[k];
    y[i] = s / L[i][i];
  }
  return true;
}

}  // namespace

IkResult solve_tcp_ik(const Posed& X_W_base, const Posed& target, const double q_start[7], const IkOptions& opt) {
  IkResult r;
  for (int i = 0; i < kArmDof; ++i) r.q[i] = std::clamp(q_start[i], kJointLower[i], kJointUpper[i]);
  const Quatd q_target = to_quat(target.R);
  Kinematics<double> k;
  for (r.iterations = 0; r.iterations <= opt.max_iterations; ++r.iterations) {
    forward_kinematics(r.q, static_cast<const double*>(nullptr), X_W_base, k);
    const Vec3d dp = target.p - k.X_W[kTcp].p;
    // rotation error as an angular velocity: 2 vec(q_target conj(q_tcp)), sign chosen so w >= 0
    Quatd e = q_target * conj(k.quat_W[kTcp]);
    if (e.w < 0) e = {-e.w, -e.x, -e.y, -e.z};
    const Vec3d dw = 2.0 * e.vec();
    r.position_error = norm(dp);
    r.rotation_error = norm(e.vec());
    if (r.position_error <= opt.position_tolerance && r.rotation_error <= opt.rotation_tolerance) {
      r.converged = true;
      break;
    }
    if (r.iterations == opt.max_iterations) break;
    Vec3d cols[kMaxDof], w[kMaxDof];
    point_jacobian(k, kTcp, k.X_W[kTcp].p, cols);
    rotation_jacobian(k, kTcp, w);
    double J[6][7];
    for (int d = 0; d < kArmDof; ++d)
      for (int i = 0; i < 3; ++i) {
        J[i][d] = cols[d][i];
        J[3 + i][d] = w[d][i];
      }
    double A[6][6], b[6] = {dp.x, dp.y, dp.z, dw.x, dw.y, dw.z}, y[6];
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) {
        double s = i == j ? opt.damping : 0.0;
        for (int d = 0; d < kArmDof; ++d) s += J[i][d] * J[j][d];
        A[i][j] = s;
      }
    if (!solve6(A, b, y)) break;
    double step[7], largest = 0;
    for (int d = 0; d < kArmDof; ++d) {
      step[d] = 0;
      for (int i = 0; i < 6; ++i) step[d] += J[i][d] * y[i];
      largest = std::max(largest, std::abs(step[d]));
    }
    const double scale = largest > opt.max_step ? opt.max_step / largest : 1.0;
    for (int d = 0; d < kArmDof; ++d) r.q[d] = std::clamp(r.q[d] + scale * step[d], kJointLower[d], kJointUpper[d]);
  }
  return r;
}

}  // namespace dgcs::panda
