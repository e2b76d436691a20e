// Signed distance from a point to a box and its gradient (host and device). Negative inside.
// Spheres: distance(sphere, box) = distance(centre, box) - radius.
#pragma once

#include "dgcs/math/se3.h"

namespace dgcs {

// A box by its pose X_WB and half side lengths (the only place half extents appear; named so).
template <class T>
struct BoxGeom {
  Pose<T> X_WB;
  Vec3<T> half_size;
};

// Signed distance of the world point c to the box; grad_W receives d(distance)/dc (unit length
// except at the measure-zero set where it is not defined; there one valid subgradient).
template <class T>
DGCS_HD T point_box_distance(const BoxGeom<T>& box, Vec3<T> c_W, Vec3<T>& grad_W) {
  const Vec3<T> p = mul_transpose(box.X_WB.R, c_W - box.X_WB.p);  // in box frame
  Vec3<T> q, s;
  for (int i = 0; i < 3; ++i) {
    s[i] = p[i] >= 0 ? T(1) : T(-1);
    q[i] = s[i] * p[i] - box.half_size[i];
  }
  const bool outside = q.x > 0 || q.y > 0 || q.z > 0;
  Vec3<T> g_local{0, 0, 0};
  T d;
  if (outside) {
    Vec3<T> m{q.x > 0 ? q.x : T(0), q.y > 0 ? q.y : T(0), q.z > 0 ? q.z : T(0)};
    d = norm(m);
    for (int i = 0; i < 3; ++i) g_local[i] = s[i] * m[i] / d;
  } else {
    int k = 0;
    if (q.y > q[k]) k = 1;
    if (q.z > q[k]) k = 2;
    d = q[k];
    g_local[k] = s[k];
  }
  grad_W = box.X_WB.R * g_local;
  return d;
}

}  // namespace dgcs
