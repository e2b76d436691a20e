// The paper's baseline seeders (section 6.4) for the projection: Rand and Rand Data.
//
// Rand: x~ = reference + spread * N(0, 1), component by component, the normals drawn from
// PhiloxStream(seed, i) for seed number i (so seed i does not depend on how many are drawn).
// The reference of a Pick-and-Place problem (pick_place_reference):
//   p   the goal region's centre, resting upright on the table: position (goal centre x, y,
//       table top + half the object's height), orientation the goal frame's (z up);
//   t   a top grasp in the object's centre: the TCP's z axis pointing down the object's z axis,
//       the fingers closing along the object's y axis (its x axis when y does not fit the
//       gripper), the TCP on the object's z axis 15 mm below its top (at its centre when the
//       object is lower than 30 mm);
//   q1, q2  the Panda's "ready" pose (panda::kReady).
// Spreads (RandSeederOptions): 0.05 m on positions, 0.3 on each quaternion component (then the
// quaternion is normalized), 0.5 rad on joints. Every component is then clipped to the bounds.
//
// Rand Data: x~ = a solution of another instance, drawn uniformly (PhiloxStream(seed, i).below)
// from a set of solutions; load_solutions() reads them from the .npz written by `dgcs solve`
// (its feasible rows only) or from a JSON list of lists.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dgcs/problem/pick_place_problem.h"

namespace dgcs {

struct RandSeederOptions {
  double position_spread = 0.05;  // [m], p and t positions
  double quat_spread = 0.3;       // per quaternion component, before normalizing
  double joint_spread = 0.5;      // [rad], q1 and q2
  double base_position_spread = 0.1;  // [m], x and y of mobile bases ("base_se2" variables)
  double base_yaw_spread = 0.3;       // [rad], their yaw
};

std::vector<double> pick_place_reference(const PickPlaceProblem& problem);

// n seeds around any problem's reference point: seed i is reference + spread * N(0,1), one
// normal per component in variable order drawn from PhiloxStream(seed, i), the spread chosen by
// the variable's kind ("pose_wxyz": position / quaternion spreads, "joints", "base_se2"); each
// pose's quaternion then normalized, every component clipped to the bounds. Throws dgcs::Error
// for a reference of the wrong size or a variable kind without a spread.
std::vector<std::vector<double>> rand_seeds(const Problem& problem, const std::vector<double>& reference,
                                            std::uint64_t seed, int n, const RandSeederOptions& options = {});

// n seeds: seed i is reference + spread * N(0,1) drawn from PhiloxStream(seed, i).
std::vector<std::vector<double>> rand_seeds(const PickPlaceProblem& problem, std::uint64_t seed, int n,
                                            const RandSeederOptions& options = {});

// n seeds, each a uniformly drawn row of `solutions` (PhiloxStream(seed, i).below(rows)).
// Throws dgcs::Error when `solutions` is empty or a row has the wrong size (`dim`).
std::vector<std::vector<double>> rand_data_seeds(const std::vector<std::vector<double>>& solutions, int dim,
                                                 std::uint64_t seed, int n);

// Solutions from a file: a `dgcs solve` .npz (rows of "x" whose "feasible" flag is set), or a
// .json file holding a list of lists of numbers. Throws dgcs::Error naming the path and the
// problem (missing entry, wrong dtype or shape, compressed npz, no feasible row, ...).
std::vector<std::vector<double>> load_solutions(const std::string& path);

// The arrays of an .npz archive (stored entries, as numpy.savez and dgcs::save_npz write them;
// a compressed one is refused), by name without ".npy".
struct NpzFile {
  std::vector<std::string> names;
  std::vector<std::string> npy_bytes;  // the .npy file of each entry (decode with decode_npy)
  const std::string* find(const std::string& name) const;
};
NpzFile read_npz(const std::string& path);

}  // namespace dgcs
