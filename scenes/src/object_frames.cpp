#include "dgcs/scenes/object_frames.h"

#include <cmath>

#include "dgcs/error.h"

namespace dgcs {
namespace {

constexpr int kPickPlaceDim = 28;      // p, t, q1, q2 (pick_place_problem.cpp)
constexpr int kPickPlaceP = 0, kPickPlaceT = 7;

// q <- Rz(pi) * q and its inverse Rz(-pi) * q, q * Rz(pi), q * Rz(-pi), for q = (w, x, y, z) at
// q[0..3]: Rz(pi) = (0, 0, 0, 1). Exact: components swapped and negated.
template <class T> void left_turn(T* q) {  // Rz(pi) * q = (-z, -y, x, w)
  const T w = q[0], x = q[1], y = q[2], z = q[3];
  q[0] = -z, q[1] = -y, q[2] = x, q[3] = w;
}
template <class T> void left_unturn(T* q) {  // Rz(-pi) * q = (z, y, -x, -w)
  const T w = q[0], x = q[1], y = q[2], z = q[3];
  q[0] = z, q[1] = y, q[2] = -x, q[3] = -w;
}
template <class T> void right_turn(T* q) {  // q * Rz(pi) = (-z, y, -x, w)
  const T w = q[0], x = q[1], y = q[2], z = q[3];
  q[0] = -z, q[1] = y, q[2] = -x, q[3] = w;
}
template <class T> void right_unturn(T* q) {  // q * Rz(-pi) = (z, -y, x, -w)
  const T w = q[0], x = q[1], y = q[2], z = q[3];
  q[0] = z, q[1] = -y, q[2] = x, q[3] = -w;
}

void require_built(const std::string& task) {
  if (!canonical_object_frames_built(task))
    throw Error("canonical object frames are built for pick-place only, not for task '" + task + "'");
}

void require_dim(const std::string& task, int x_dim) {
  if (x_dim != kPickPlaceDim)
    throw Error("canonical object frames: a " + task + " solution has " + std::to_string(kPickPlaceDim) +
                " values, this one " + std::to_string(x_dim));
}

template <class T>
void turn_solution(const std::string& task, const ObjectTurns& turns, T* x, int x_dim, bool to_turned) {
  require_built(task);
  require_dim(task, x_dim);
  if (turns.turned.empty() || !turns.turned[0]) return;
  // t = X_OG: G in the object's frame. With X_WO' = X_WO Rz(pi), X_O'G = Rz(pi)^-1 X_OG: the
  // position's x and y negated (Rz(pi) and Rz(-pi) agree on points), the rotation Rz(-pi) R.
  // Back: X_OG = Rz(pi) X_O'G.
  T* t = x + kPickPlaceT;
  t[0] = -t[0], t[1] = -t[1];
  if (to_turned) left_unturn(t + 3); else left_turn(t + 3);
  // p = X_WP: the object's frame at the place. The TCP there is X_WP X_OG = (X_WP Rz(pi)) X_O'G.
  T* p = x + kPickPlaceP;
  if (to_turned) right_turn(p + 3); else right_unturn(p + 3);
}

}  // namespace

bool ObjectTurns::any() const {
  for (char c : turned)
    if (c) return true;
  return false;
}

bool canonical_object_frames_built(const std::string& task) { return task == "pick-place"; }

ObjectTurns to_canonical_object_frames(Scene& scene) {
  require_built(scene.task);
  ObjectTurns turns;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    Box& b = scene.objects[i];
    const Quatd& q = b.pose.quat_wxyz;
    const double n2 = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
    if (!std::isfinite(n2) || std::fabs(n2 - 1) > 1e-6)
      throw Error("canonical object frames: objects[" + std::to_string(i) + "] ('" + b.name +
                  "') has a pose quaternion that is not finite or not of unit norm");
    // the object's x axis in the world: R(q) e_x
    const double ax = 1 - 2 * (q.y * q.y + q.z * q.z), ay = 2 * (q.x * q.y + q.w * q.z);
    const bool turn = ax < 0 || (ax == 0 && ay < 0);
    if (turn) {
      double c[4] = {q.w, q.x, q.y, q.z};
      right_turn(c);
      b.pose.quat_wxyz = Quatd{c[0], c[1], c[2], c[3]};
    }
    turns.turned.push_back(turn ? 1 : 0);
  }
  return turns;
}

void solution_to_turned_frames(const std::string& task, const ObjectTurns& turns, double* x, int x_dim) {
  turn_solution(task, turns, x, x_dim, true);
}
void solution_from_turned_frames(const std::string& task, const ObjectTurns& turns, double* x, int x_dim) {
  turn_solution(task, turns, x, x_dim, false);
}
void solution_to_turned_frames(const std::string& task, const ObjectTurns& turns, float* x, int x_dim) {
  turn_solution(task, turns, x, x_dim, true);
}
void solution_from_turned_frames(const std::string& task, const ObjectTurns& turns, float* x, int x_dim) {
  turn_solution(task, turns, x, x_dim, false);
}

}  // namespace dgcs
