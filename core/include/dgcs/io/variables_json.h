// Variable values as JSON, by variable name (the `dgcs check` input and `dgcs example` output):
//   {"format": "dgcs-variables", "version": 1, "task": "pick-place",
//    "variables": {"p": [x, y, z, qw, qx, qy, qz], "t": [...], "q1": [7 joints], "q2": [...]}}
// Every variable of the problem must be present with its exact size and finite values;
// unknown names are refused. Messages name the field.
#pragma once

#include <string>
#include <vector>

#include "dgcs/problem/problem.h"

namespace dgcs {

std::vector<double> parse_variables_json(const std::string& text, const Problem& problem);
std::string variables_to_json(const Problem& problem, const double* x);

}  // namespace dgcs
