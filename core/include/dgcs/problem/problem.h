// A constraint problem: variables, constraint blocks phi_eq(x) = 0 / phi_ineq(x) <= 0 with a
// block-sparse exact Jacobian, bounds, and the constraint graph with its sampling order.
// Modelled on OMPL's Constraint (function / jacobian) with stacked blocks writing parts of
// one vector. Immutable once built; evaluate() is const and thread-safe.
#pragma once

#include <string>
#include <vector>

namespace dgcs {

enum class ConstraintType { kEquality, kInequality };

// The unit of a block's rows, for the scale of the analytic term (docs/constraints.md, "Row
// scales"): the networks' beta ||S phi||^2 should weigh a 1 cm position error like a ~1 degree
// rotation error. Ipopt, the projection and check_violation see phi unscaled.
enum class RowUnit {
  kMetre,        // positions, distances, clearances [m]: scale 1, the reference
  kAngle,        // about an angle in radians: sines / dot products of unit axes, |q|^2 - 1
  kHalfAngle,    // about half an angle: the vector part of a quaternion error (sin(theta / 2))
  kMetreSquared  // x^2 - l^2 (grasp_on_face): scaled per instance by 1 / (2 l)
};

// The length that counts as much as one degree in the analytic term: 1 cm.
constexpr double kMetresPerDegree = 0.01;
// The scale of a unitless row: an angle of 1 degree (pi / 180 rad) reads as 0.01, as 1 cm does.
constexpr double kAngleRowScale = kMetresPerDegree / (3.14159265358979323846 / 180);  // 0.5730
constexpr double kHalfAngleRowScale = 2 * kAngleRowScale;                              // 1.1459

// The scale of a row of `unit` (kMetreSquared has none of its own: its blocks give theirs).
inline double row_scale(RowUnit unit) {
  switch (unit) {
    case RowUnit::kAngle: return kAngleRowScale;
    case RowUnit::kHalfAngle: return kHalfAngleRowScale;
    default: return 1.0;
  }
}
const char* row_unit_name(RowUnit unit);  // "m", "rad", "half_rad", "m2"

struct VariableInfo {
  std::string name;    // "p", "t", "q1", ...
  std::string kind;    // "pose_wxyz" (position then quat_wxyz), "joints", "base_se2"
  std::string meaning; // e.g. "X_WP: the object's placement in the world"
  int offset = 0;
  int size = 0;
};

struct BlockInfo {
  std::string name;            // e.g. "collision_pick[link4,obstacle_1]"
  std::string family;          // e.g. "collision_pick"
  ConstraintType type = ConstraintType::kEquality;
  int row = 0, rows = 0;       // rows [row, row + rows) of phi
  std::vector<int> vars;       // indices of the variables it touches (ascending)
  int cols = 0;                // sum of their sizes: the block's Jacobian is rows x cols, dense
  int jac_offset = 0;          // where its values start in the Jacobian value array
  RowUnit unit = RowUnit::kMetre;  // what its rows measure
  double scale = 1;            // s of the analytic term's ||S phi||^2 (ProblemBatch); not Ipopt's
};

// One factor of the sampling order: P(variable | parents, tau).
struct Factor {
  std::string variable;
  std::vector<std::string> parents;
};

class Problem {
 public:
  virtual ~Problem() = default;
  virtual std::string task() const = 0;

  int num_variables() const { return n_; }
  int num_constraints() const { return m_; }
  int jacobian_nnz() const { return nnz_; }
  const std::vector<VariableInfo>& variables() const { return variables_; }
  const std::vector<BlockInfo>& blocks() const { return blocks_; }
  const std::vector<double>& lower() const { return lower_; }
  const std::vector<double>& upper() const { return upper_; }
  const std::vector<Factor>& sampling_order() const { return sampling_order_; }
  const VariableInfo& variable(const std::string& name) const;  // throws on an unknown name

  // Row and column of every Jacobian value, in the order evaluate() writes them.
  void jacobian_structure(int* rows, int* cols) const;

  // phi(x) into f (num_constraints values); the Jacobian values into jac (jacobian_nnz values,
  // nullptr to skip). The same in float for the networks.
  virtual void evaluate(const double* x, double* f, double* jac) const = 0;
  virtual void evaluate(const float* x, float* f, float* jac) const = 0;

 protected:
  // Appends a block whose variables are the set bits of var_mask (bit v: variables_[v]).
  void add_block(const std::string& family, const std::string& name, ConstraintType type, int rows, int var_mask,
                 RowUnit unit = RowUnit::kMetre, double scale = 1);

  // Called by implementations once variables_, blocks_ (name, family, type, rows, vars),
  // bounds and the sampling order are filled: computes offsets, cols and sizes.
  void finalize_layout();

  std::vector<VariableInfo> variables_;
  std::vector<BlockInfo> blocks_;
  std::vector<double> lower_, upper_;
  std::vector<Factor> sampling_order_;

 private:
  int n_ = 0, m_ = 0, nnz_ = 0;
};

// How far x is from feasible, block by block: equality rows |phi|, inequality rows max(0, phi),
// bounds max(0, lower - x, x - upper). Non-finite values count as infinitely violated.
struct BlockViolation {
  std::string name, family;
  ConstraintType type;
  int rows;
  double max_violation;   // over the block's rows
  double max_value;       // the largest raw phi (signed) of the block
};

struct ViolationReport {
  std::vector<BlockViolation> blocks;
  std::vector<double> bound_violation;  // per variable (max over its components)
  double max_equality = 0, max_inequality = 0, max_bound = 0;
  double max_violation() const;
  bool feasible(double tolerance) const { return max_violation() <= tolerance; }
};

ViolationReport check_violation(const Problem& problem, const double* x);

// `seed` with every "base_se2" yaw (an angle: its third value) outside its bounds shifted by
// 2 pi k into [mid - pi, mid + pi), mid the middle of its bounds; other values unchanged. The
// projection starts from it (a yaw 2 pi off is the same heading), and the held-out metric of
// training checks the seeds after it. `seed` must have the problem's size.
std::vector<double> wrap_seed_yaws(const Problem& problem, const std::vector<double>& seed);

// Default feasibility tolerance of the constraint check (metres, radians-ish units of phi).
constexpr double kFeasibilityTolerance = 1e-6;

}  // namespace dgcs
