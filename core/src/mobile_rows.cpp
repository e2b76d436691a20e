// Host helpers of the two-robot rows (mobile_rows.h): an arm's geometry, an object's geometry.
#include "dgcs/problem/mobile_rows.h"

#include <algorithm>
#include <cmath>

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
ObjectGeom<T> make_object_geom(const Vec3<T>& size, T opening_clearance, T finger_inset) {
  ObjectGeom<T> O;
  // computed in double so that the float geometry is the double one rounded
  const double sz[3] = {double(size.x), double(size.y), double(size.z)};
  const double clearance = double(opening_clearance), inset = double(finger_inset);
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

template ArmGeom<double> make_arm_geom<double>(const Pose<double>&);
template ArmGeom<float> make_arm_geom<float>(const Pose<float>&);
template ObjectGeom<double> make_object_geom<double>(const Vec3<double>&, double, double);
template ObjectGeom<float> make_object_geom<float>(const Vec3<float>&, float, float);

}  // namespace dgcs::mobile
