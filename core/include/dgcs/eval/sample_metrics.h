// The paper's sample metrics (section 6.3) on assignments x of a problem's variables, in one
// documented metric (docs/factored.md, "The metrics"):
//   d(x, y)^2 = sum over the variables of
//     pose_wxyz: w_pos^2 |p - p'|^2 + w_rot^2 theta(q, q')^2   (theta: the rotation angle between
//                the two rotations, sign-free: q and -q are the same rotation, in [0, pi])
//     joints:    w_joint^2 |q - q'|^2                          (radians)
//     base_se2:  w_pos^2 |xy - xy'|^2 + w_rot^2 wrap(yaw - yaw')^2
//     other:     w_pos^2 |x - x'|^2
// Positions in metres, angles in radians; the default weights make one degree count as one
// centimetre (w_rot = w_joint = 0.01 / (pi / 180) = 0.573 m/rad, w_pos = 1), the analytic term's
// row-scale convention (dgcs/problem/problem.h kMetresPerDegree). d is in metre-equivalents.
//   precision(S, R) = mean over s in S of min over r in R of d(s, r)   (samples -> reference)
//   coverage(S, R)  = mean over r in R of min over s in S of d(r, s)   (reference -> samples)
// (lower is better for both), and the mode coverage = |modes(R) n modes(S)| / |modes(R)|.
#pragma once

#include <cstdint>
#include <vector>

#include "dgcs/problem/problem.h"

namespace dgcs::eval {

struct DistanceWeights {
  double position = 1.0;                   // per metre (positions, base x and y, other variables)
  double rotation = kMetresPerDegree * 180.0 / 3.14159265358979323846;  // per radian of rotation angle or yaw
  double joint = kMetresPerDegree * 180.0 / 3.14159265358979323846;     // per radian of a joint
};

// The rotation angle between two quaternions (w, x, y, z; normalized here), in [0, pi]; the same
// for q and -q. Computed as 4 atan2(|a - b|, |a + b|) with b's sign chosen so that a . b >= 0
// (accurate near 0, unlike 2 acos|a . b|). Throws dgcs::Error on a zero or non-finite quaternion.
double rotation_angle(const double* qa, const double* qb);
// yaw difference wrapped into [-pi, pi].
double wrap_angle(double a);

// d(a, b) over `variables` (each x holds the variables' offsets and sizes). Throws dgcs::Error
// naming the variable when its kind's size does not fit (pose_wxyz 7, base_se2 3).
double solution_distance(const std::vector<VariableInfo>& variables, const double* a, const double* b,
                         const DistanceWeights& w = {});

// Mean over the n_from rows of `from` of the distance to the nearest of the n_to rows of `to`
// (rows of dim values). NaN when either set is empty. threads: at most this many (0: one per
// online CPU), used only for large sets; each row's minimum is one thread's serial loop and the
// rows are summed in order, so the result is the same for every thread count.
double mean_nearest_distance(const std::vector<VariableInfo>& variables, int dim, const std::vector<double>& from,
                             const std::vector<double>& to, const DistanceWeights& w = {}, int threads = 0);
// Mean over the rows of the distance to the nearest other row (the set's own nearest-neighbour
// scale); NaN with fewer than two rows. threads as above.
double mean_nearest_other(const std::vector<VariableInfo>& variables, int dim, const std::vector<double>& rows,
                          const DistanceWeights& w = {}, int threads = 0);

// |set(reference) n set(samples)| / |set(reference)|; NaN when reference is empty.
double mode_coverage(const std::vector<int>& sample_modes, const std::vector<int>& reference_modes);

}  // namespace dgcs::eval
