// C_v, the channels of tau (docs/tau.md: 0 depth, 1 first object's initial footprint, 2 goal
// region / second object's initial footprint (assembly), 3 obstacles) that the factored model's
// module of variable v sees (the paper, section 5: "each module only gets as input the relevant
// masks"). The table and why: docs/factored.md, "Channels per variable".
#pragma once

#include <string>
#include <vector>

namespace dgcs {

// C_v of `variable` in `task` (ascending). Throws dgcs::Error naming the task and variable when the
// table has no entry (a new task or variable must be given its channels).
std::vector<int> factor_tau_channels(const std::string& task, const std::string& variable);

}  // namespace dgcs
