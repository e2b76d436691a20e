#pragma once
// A sampling order of a problem's variables other than its own (Problem::sampling_order()), for the
// factored model (docs/factored.md): parsed from text, its parents derived from the constraint
// blocks, and checked against the contract every factored model relies on: each variable once,
// parents sampled before it, and every block's variables within {v} + Pa(v) of its last-sampled v
// (so each factor's analytic term sees all it needs).
#include <string>
#include <vector>

#include "dgcs/problem/problem.h"

namespace dgcs {

// Throws Error naming the first broken rule (unknown or repeated variable, a missing one, a parent
// sampled later, a block that needs a variable its last-sampled variable does not condition on).
void check_sampling_order(const Problem& problem, const std::vector<Factor>& order);

// "v1,v2,...": the variables in the order they are sampled, each one's parents the smallest set its
// blocks need (the other variables of the blocks whose last-sampled variable it is), most recently
// sampled first. The result passes check_sampling_order; errors name the offending entry.
std::vector<Factor> parse_sampling_order(const Problem& problem, const std::string& text);

// "p, t|p, q1|t, q2|t,p": the order as text, for logs and errors.
std::string sampling_order_text(const std::vector<Factor>& order);

}  // namespace dgcs
