// The paper's baseline seeders (section 6.4) for the projection: Rand and Rand Data. Task-free:
// a task gives the Rand reference point (TaskSpec::reference_point in
// scenes/include/dgcs/scenes/task.h; Pick-and-Place's is pick_place_reference in
// scenes/include/dgcs/scenes/pick_place_task.h), and the solutions of Rand Data come from the
// caller (load_solutions in dgcs/io/solutions_file.h reads them from a file).
//
// Rand: x~ = reference + spread * N(0, 1), component by component, the normals drawn from
// PhiloxStream(seed, i) for seed number i (so seed i does not depend on how many are drawn).
// Spreads (RandSeederOptions) by the variable's kind: 0.05 m on pose positions, 0.3 on each
// quaternion component (then the quaternion is normalized), 0.5 rad on joints, 0.1 m and 0.3 rad
// on a mobile base's position and yaw. Every component is then clipped to the bounds.
//
// Rand Data: x~ = a solution of another instance, drawn uniformly (PhiloxStream(seed, i).below)
// from a set of solutions.
#pragma once

#include <cstdint>
#include <vector>

#include "dgcs/problem/problem.h"

namespace dgcs {

struct RandSeederOptions {
  double position_spread = 0.05;  // [m], p and t positions
  double quat_spread = 0.3;       // per quaternion component, before normalizing
  double joint_spread = 0.5;      // [rad], q1 and q2
  double base_position_spread = 0.1;  // [m], x and y of mobile bases ("base_se2" variables)
  double base_yaw_spread = 0.3;       // [rad], their yaw
};

// n seeds around any problem's reference point: seed i is reference + spread * N(0,1), one
// normal per component in variable order drawn from PhiloxStream(seed, i), the spread chosen by
// the variable's kind ("pose_wxyz": position / quaternion spreads, "joints", "base_se2"); each
// pose's quaternion then normalized, every component clipped to the bounds. Throws dgcs::Error
// for a reference of the wrong size or a variable kind without a spread.
std::vector<std::vector<double>> rand_seeds(const Problem& problem, const std::vector<double>& reference,
                                            std::uint64_t seed, int n, const RandSeederOptions& options = {});

// n seeds, each a uniformly drawn row of `solutions` (PhiloxStream(seed, i).below(rows)).
// Throws dgcs::Error when `solutions` is empty or a row has the wrong size (`dim`).
std::vector<std::vector<double>> rand_data_seeds(const std::vector<std::vector<double>>& solutions, int dim,
                                                 std::uint64_t seed, int n);

// A mix of a generator's seeds with Rand seeds (`dgcs sample --rand-share`, bench_trials): seed i
// of a batch is a Rand seed when floor((i + 1) share) > floor(i share), so the share is spread
// evenly and seed 0 stays the generator's (share 0.5: generator, Rand, generator, ...; 0.25: every
// fourth). A generator's seeds miss the instances it has not learned (they cluster where its
// training data were); the Rand seeds keep every instance reachable.
bool is_rand_in_mix(int i, double share);

// Replaces seeds[i] by others[i] at the positions is_rand_in_mix(i, share) picks (a mix with any
// other seeder's seeds of the same indices, e.g. Rand Data's). Throws dgcs::Error for a share
// outside [0, 1] (or NaN) or fewer `others` than seeds.
void mix_in_seeds(const std::vector<std::vector<double>>& others, double share, std::vector<std::vector<double>>& seeds);

// Replaces seeds[i] by Rand seed i (rand_seeds(problem, reference, seed, n)[i]: PhiloxStream(seed,
// i)) at the positions is_rand_in_mix(i, share) picks; the others are left as they are. Throws
// dgcs::Error for a share outside [0, 1] (or NaN) and as rand_seeds does.
void mix_in_rand_seeds(const Problem& problem, const std::vector<double>& reference, std::uint64_t seed, double share,
                       std::vector<std::vector<double>>& seeds, const RandSeederOptions& options = {});

// At most k rows of `rows`, evenly spread: rows[floor(i n / k)] for i < k (all of them when
// n <= k). The shipped Rand Data pools (`dgcs dataset pool`) and bench_trials --pool-rows use it.
std::vector<std::vector<double>> thin_rows(const std::vector<std::vector<double>>& rows, std::size_t k);

// How far a seed is from feasible, as the analytic term measures it (docs/constraints.md): the
// sum over phi's rows of (s_b v)^2, v = phi on equality rows and max(0, phi) on inequality rows,
// s_b the block's row scale, plus each component's squared distance outside its bounds; taken at
// wrap_seed_yaws(seed), where the projection starts. Non-finite: +infinity.
double seed_violation_sq(const Problem& problem, const std::vector<double>& seed);

// The order in which to try seeds (bench_trials --rank-from, dgcs solve|sample --rank-from): the
// candidates sorted by seed_violation_sq, each taken unless it lies within `min_distance` of one
// already taken (distance: the root mean square over components of the difference divided by the
// component's bound range), so that a cluster of near-equal seeds costs one trial; the skipped
// ones follow in the same order. Returns min(n, candidates) seeds. Deterministic (ties keep the
// candidates' order). Throws dgcs::Error for a negative n or min_distance, or a seed of the wrong size.
std::vector<std::vector<double>> rank_seeds(const Problem& problem, const std::vector<std::vector<double>>& candidates, int n,
                                            double min_distance);

}  // namespace dgcs
