// Inverse kinematics of the Panda's TCP by damped least squares (Levenberg-Marquardt on the
// 6-D pose error, joint limits by clamping). Used to make good joint seeds for the projection,
// not as a constraint solver: the projection decides feasibility.
#pragma once

#include "dgcs/math/se3.h"

namespace dgcs::panda {

struct IkOptions {
  int max_iterations = 100;
  double damping = 1e-2;          // lambda^2 of (J J^T + lambda^2 I)
  double position_tolerance = 1e-6;  // [m]
  double rotation_tolerance = 1e-6;  // |vec of the quaternion error|
  double max_step = 0.5;          // largest joint change per iteration [rad]
};

struct IkResult {
  double q[7];
  bool converged = false;
  int iterations = 0;
  double position_error = 0, rotation_error = 0;
};

// Moves q (starting at q_start) until the TCP is at X_W_tcp_target (any quaternion sign).
// X_W_base: the arm's link0 in the world (a fixed base).
IkResult solve_tcp_ik(const Posed& X_W_base, const Posed& X_W_tcp_target, const double q_start[7],
                      const IkOptions& options = {});

}  // namespace dgcs::panda
