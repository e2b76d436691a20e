// The generic half of a task's problem: from a task's evaluation description (block_sinks.h:
// `Eval` with Vars, Params<T> and evaluate<T, Sink>) it gives Problem::evaluate in double and in
// float, the parameters in both precisions, and the block layout recorded from one evaluation.
// A task's problem class derives from TaskProblem<Eval>, fills variables, bounds and the
// sampling order, and names its blocks (record_layout). The batched backends (cpu/, kernels/)
// find the description of a problem through TaskProblem<Eval> as well.
#pragma once

#include <algorithm>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/problem/block_sinks.h"
#include "dgcs/problem/problem.h"

namespace dgcs {

// What a task says about one block it emitted: names, type and the unit of its rows (the
// scale of the analytic term follows from the unit: problem.h, row_scale).
struct BlockDescription {
  std::string family, name;
  ConstraintType type = ConstraintType::kEquality;
  RowUnit unit = RowUnit::kMetre;
  double scale = 0;  // 0: row_scale(unit); else this scale (rows of m^2, scaled per instance)
};

// The scale of a kMetreSquared row x^2 - l^2 (grasp_on_face): near its boundary it is about
// 2 l (x - l), so 1 / (2 l) makes it read in metres; l the mean over the object's axes of
// half side - inset (at least 1 mm).
inline double metre_squared_scale(const double half[3], double inset) {
  double l = 0;
  for (int k = 0; k < 3; ++k) l += std::max(half[k] - inset, 1e-3) / 3;
  return 1 / (2 * l);
}

template <class Eval>
class TaskProblem : public Problem {
 public:
  using Task = Eval;
  using Vars = typename Eval::Vars;
  using ParamsD = typename Eval::template Params<double>;
  using ParamsF = typename Eval::template Params<float>;

  void evaluate(const double* x, double* f, double* jac) const override {
    blocks::ArraySink<double, Vars> sink{f, jac};
    Eval::evaluate(params_, x, sink);
  }
  void evaluate(const float* x, float* f, float* jac) const override {
    blocks::ArraySink<float, Vars> sink{f, jac};
    Eval::evaluate(params_f_, x, sink);
  }

  const ParamsD& params() const { return params_; }
  const ParamsF& params_float() const { return params_f_; }

 protected:
  // The float parameters are the double ones rounded (`to_float`: every decision, such as which
  // axes are graspable, taken once in double).
  TaskProblem(ParamsD params, ParamsF params_float) : params_(std::move(params)), params_f_(std::move(params_float)) {}

  // The blocks, in evaluation order, from one evaluation at x0 (a point where every block is
  // emitted: the templates emit the same blocks everywhere); `describe` names each.
  void record_layout(const std::vector<double>& x0,
                     const std::function<BlockDescription(const blocks::BlockEntry&)>& describe) {
    DGCS_CHECK(int(x0.size()) == Vars::kNumX, "record_layout: x0 has " + std::to_string(x0.size()) + " values, the task " +
                                                   std::to_string(Vars::kNumX));
    blocks::LayoutSink<Vars> sink;
    Eval::evaluate(params_, x0.data(), sink);
    for (const auto& e : sink.entries) {
      const BlockDescription d = describe(e);
      add_block(d.family, d.name, d.type, e.rows, e.var_mask, d.unit, d.scale > 0 ? d.scale : row_scale(d.unit));
    }
    finalize_layout();
  }

  ParamsD params_;
  ParamsF params_f_;
};

}  // namespace dgcs
