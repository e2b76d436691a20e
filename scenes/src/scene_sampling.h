// Internal helpers of the scenes library (not installed): the pieces the scene samplers
// (pick_place_sampler.cpp, handover_sampler.cpp, assembly_sampler.cpp) share, and the IK of the
// mode seeds (pick_place_modes.cpp, handover_task.cpp, assembly_task.cpp). Every function does
// its arithmetic in the order the samplers always did, so no sampled scene or seed changes (the
// golden values of tests/test_pick_place_sampler.cpp, test_handover_task.cpp and
// test_assembly_sampler.cpp hold these to the last bit).
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "dgcs/error.h"
#include "dgcs/math/philox.h"
#include "dgcs/math/se3.h"
#include "dgcs/robot/panda.h"
#include "dgcs/robot/panda_ik.h"
#include "dgcs/scene.h"

namespace dgcs::scene_sampling {

// A footprint's bounding circle (centre, radius) on the table top.
struct Circle {
  double x, y, r;
};

// Half the diagonal of an sx x sy footprint. sqrt is correctly rounded (IEEE 754); std::hypot
// is not required to be.
inline double half_diagonal(double sx, double sy) { return std::sqrt(sx * sx + sy * sy) / 2; }
inline double distance(double ax, double ay, double bx, double by) {
  const double dx = ax - bx, dy = ay - by;
  return std::sqrt(dx * dx + dy * dy);
}

// Whether the four corners of a footprint (centre, full sides, yaw) lie on the table top of a
// distribution D (D::kTableSize, centred at the origin), at least `inset` inside its edges.
template <class D>
bool footprint_on_table(double cx, double cy, double sx, double sy, double yaw, double inset = 0) {
  const double c = std::cos(yaw), s = std::sin(yaw), hx = sx / 2, hy = sy / 2;
  const double tx = D::kTableSize[0] / 2 - inset, ty = D::kTableSize[1] / 2 - inset;
  for (const double ex : {-hx, hx})
    for (const double ey : {-hy, hy}) {
      const double x = cx + c * ex - s * ey, y = cy + s * ex + c * ey;
      if (!(std::fabs(x) <= tx && std::fabs(y) <= ty)) return false;
    }
  return true;
}

// The random source of one scene: the main stream PhiloxStream(seed, stream), replaced by a
// fresh one (stream + k, k = 1, 2, ...) whenever an item is rejected too often in a row; after
// max_fresh fresh streams, dgcs::Error naming the sampler (`who`) and the item.
class Draws {
 public:
  Draws(const char* who, std::uint64_t seed, std::uint64_t stream, int max_fresh)
      : who_(who), seed_(seed), stream_number_(stream), max_fresh_(max_fresh), stream_(seed, stream) {}
  // The draws of a distribution D (D::kStream, D::kMaxFreshStreams).
  template <class D>
  static Draws of(const char* who, std::uint64_t seed) {
    return Draws(who, seed, D::kStream, D::kMaxFreshStreams);
  }
  double uniform(double lo, double hi) { return stream_.uniform(lo, hi); }
  std::uint32_t below(std::uint32_t n) { return stream_.below(n); }
  void fresh_stream(const std::string& what) {
    if (++fresh_ > max_fresh_)
      throw Error(std::string(who_) + "(seed " + std::to_string(seed_) + "): cannot place " + what + " after " +
                  std::to_string(max_fresh_) + " fresh streams");
    stream_ = PhiloxStream(seed_, stream_number_ + std::uint64_t(fresh_));
  }

 private:
  const char* who_;
  std::uint64_t seed_, stream_number_;
  int max_fresh_;
  PhiloxStream stream_;
  int fresh_ = 0;
};

inline PoseWxyz pose_at(double x, double y, double z, double yaw) {
  PoseWxyz p;
  p.position = {x, y, z};
  p.quat_wxyz = quat_from_yaw(yaw);
  return p;
}

// A scene of `task` and `seed` with the distribution D's table (D::kTableSize, its top at z = 0,
// centred at the origin) and nothing else yet.
template <class D>
Scene table_scene(const char* task, std::uint64_t seed) {
  Scene scene;
  scene.version = Scene::kFormatVersion;
  scene.task = task;
  scene.seed = seed;
  scene.table.name = "table";
  scene.table.pose = pose_at(0, 0, -D::kTableSize[2] / 2, 0);
  scene.table.size = {D::kTableSize[0], D::kTableSize[1], D::kTableSize[2]};
  return scene;
}

// The IK of a mode seed's TCP pose from an arm's link0 X_W_link0: damped least squares
// (panda::solve_tcp_ik) from the ready pose turned towards the target, then from up to five
// uniform random starts (7 draws each, in joint order); the first that converges, else the
// closest (position + rotation error). Writes the 7 joints to q.
inline void seed_ik(const Posed& X_W_link0, const Posed& target, PhiloxStream& rng, double* q) {
  panda::IkResult best{};
  double best_err = 1e30;
  for (int attempt = 0; attempt < 6; ++attempt) {
    double start[7];
    for (int i = 0; i < 7; ++i)
      start[i] = attempt == 0 ? panda::kReady[i] : rng.uniform(panda::kJointLower[i], panda::kJointUpper[i]);
    if (attempt == 0) {  // turn the ready pose towards the target
      const Vec3d d = inverse(X_W_link0) * target.p;
      start[0] = std::atan2(d.y, d.x);
    }
    const panda::IkResult r = panda::solve_tcp_ik(X_W_link0, target, start);
    const double err = r.position_error + r.rotation_error;
    if (err < best_err) {
      best = r;
      best_err = err;
    }
    if (r.converged) break;
  }
  for (int i = 0; i < 7; ++i) q[i] = best.q[i];
}

}  // namespace dgcs::scene_sampling

namespace dgcs::scene_sampling {

// --- The kHard presets' shared pieces (docs/scene-format.md, "Difficulty presets").

// A candidate box on the table top: centre, full sides, height, yaw.
struct BoxDraw {
  double x, y, sx, sy, sz, yaw;
  Circle circle() const { return {x, y, half_diagonal(sx, sy)}; }
};

// Clearance of two bounding circles (centre distance - both radii).
inline double gap(const Circle& a, const Circle& b) { return distance(a.x, a.y, b.x, b.y) - a.r - b.r; }

// Draws candidates (draw(rng) -> BoxDraw) until accept(candidate); after max_rejections in a row,
// a fresh stream (Draws::fresh_stream). The box rests upright on the table top.
template <class DrawFn, class AcceptFn>
Box place_box(Draws& rng, const std::string& name, int max_rejections, DrawFn draw, AcceptFn accept) {
  for (;;) {
    for (int attempt = 0; attempt < max_rejections; ++attempt) {
      const BoxDraw c = draw(rng);
      if (accept(c)) {
        Box b;
        b.name = name;
        b.size = {c.sx, c.sy, c.sz};
        b.pose = pose_at(c.x, c.y, c.sz / 2, c.yaw);
        return b;
      }
    }
    rng.fresh_stream(name);
  }
}

// An obstacle of bounding radius rc next to a target circle t: the gap U[lo, hi), then the
// direction U[-pi, pi).
inline void near_circle(Draws& g, const Circle& t, double rc, double lo, double hi, BoxDraw& c) {
  const double d = t.r + rc + g.uniform(lo, hi), th = g.uniform(-3.141592653589793, 3.141592653589793);
  c.x = t.x + d * std::cos(th);
  c.y = t.y + d * std::sin(th);
}

// The stream of draw `draw` of a kHard preset: kHardStream + draw * kStreamsPerDraw (its fresh
// streams follow it: + 1, + 2, ...).
constexpr std::uint64_t kStreamsPerDraw = 0x100;

}  // namespace dgcs::scene_sampling
