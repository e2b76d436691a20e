// The structured (factored) model of the paper's section 5 (eq. (8) for Pick-and-Place): one
// conditional generator and one critic per variable v of the problem's constraint graph
// (Problem::sampling_order()), sampled ancestrally in the graph's order:
//   x_v ~ G_v(z_v; Enc_v(tau[C_v]), c(x_Pa(v)))      critic D_v(c(x_v), c(x_Pa(v)); Enc'_v(tau[C_v]))
// Parents enter by concatenation, in their critic input form c (positions, joints and bases
// standardized on the train rows, rotations as two columns of R, yaw as (cos, sin): model.h
// CriticInput), in the order the graph lists them. C_v are the tau channels relevant to v (each
// module gets only the masks it needs; the table per task: docs/factored.md). Each factor has its
// own weight beta_v of the analytic term, restricted to the constraint blocks whose last-sampled
// variable is v (factor_block_weight).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dgcs/nn/model.h"
#include "dgcs/problem/problem.h"

namespace dgcs::nn {

struct FactorNet {
  std::string variable;               // v
  std::vector<std::string> parents;   // Pa(v), in the graph's order
  int offset = 0, size = 0;           // x_v = x[offset, offset + size)
  std::vector<int> parent_offsets, parent_sizes;  // where each parent lies in x
  std::vector<int> channels;          // C_v: tau channels (ascending, distinct)
  int z_dim = 0;                      // z_v
  double beta = 0;                    // beta_v, the weight of v's analytic term
  CriticInput x_input;                // c(x_v): x_v's critic input form (offsets from 0); non-empty
  CriticInput parent_input;           // c(x_Pa): over the parents' values concatenated; empty iff no parent
  ConditionalNet generator;           // side [z_v, c(x_Pa)] -> x_v (ends in v's head)
  ConditionalNet critic;              // side [c(x_v), c(x_Pa)] -> one score

  int parent_dim() const;             // raw values of the parents
  int parent_code_dim() const;        // critic_input_dim(parent_input, parent_dim()); 0 without parents
  int code_dim() const;               // critic_input_dim(x_input, size)
  Shape tau_shape(const Shape& full) const;  // {|C_v|, H, W}
};

struct FactoredModel {
  int x_dim = 0;
  Shape tau_shape;                    // the full tau's, e.g. {4, 64, 128}
  std::vector<FactorNet> factors;     // in the graph's order: every parent before its child
};

// The shape and graph checks; throws dgcs::Error naming the factor and the part
// ("factors[2] (q1).critic.mlp...", "factors[1] (t): parent 'q1' is not sampled before it").
void validate_factored_model(const FactoredModel& model);

// Sizes of every factor's networks (the joint model's GanModelConfig fields, per factor).
struct FactoredModelConfig {
  int z_dim = 16;
  std::vector<int> encoder_channels = {16, 32, 64, 64};
  int encoder_kernel = 4;
  int feature_dim = 64;
  std::vector<int> generator_hidden = {256, 256, 256};
  std::vector<int> critic_hidden = {256, 256, 256};
  float slope = 0.2f;
  Shape tau_shape = {4, 64, 128};
};

// A factored model for a problem's variables and graph: per factor, v's head (head_for_variables
// on v alone), the critic input forms standardized on training rows x (rows x num_variables),
// the channels channels_of(v) and the weight beta_of(v). Throws dgcs::Error naming what is wrong
// (a variable that the graph does not sample, a parent listed after its child, a channel out of
// range).
FactoredModel make_factored_model(const std::vector<VariableInfo>& variables, const std::vector<Factor>& order,
                                  const std::vector<double>& lower, const std::vector<double>& upper, const float* x,
                                  std::int64_t rows, const FactoredModelConfig& config,
                                  const std::function<std::vector<int>(const std::string&)>& channels_of,
                                  const std::function<double(const std::string&)>& beta_of);

// The block weight of factor `variable`'s analytic term (BatchOptions::block_weight): 1 for the
// blocks whose last-sampled variable (in `order`) is `variable`, 0 for the others. Every block
// gets weight 1 in exactly one factor. Throws dgcs::Error when `variable` is not in `order`.
std::function<double(const BlockInfo&)> factor_block_weight(const std::vector<VariableInfo>& variables,
                                                            const std::vector<Factor>& order, const std::string& variable);

// The model as JSON (the factored checkpoint's "architecture") and back (checked, fields named).
std::string factored_model_to_json(const FactoredModel& model);
FactoredModel factored_model_from_json(const std::string& text);

// tau[C]: the channels `channels` of n images of shape full (C x H x W), into out (n x |C| x H x W).
void gather_tau_channels(const float* tau, std::int64_t n, const Shape& full, const std::vector<int>& channels, float* out);

}  // namespace dgcs::nn
