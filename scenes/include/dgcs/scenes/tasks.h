// The tasks dgcs knows, by name, and the constraint problem of a scene of each.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dgcs/problem/problem.h"
#include "dgcs/scene.h"

namespace dgcs {

// "pick-place", "assembly", "handover".
const std::vector<std::string>& known_tasks();

// Throws dgcs::Error naming the known tasks when `task` is not one of them.
void require_known_task(const std::string& task);

// The constraint problem of a scene (its task decides which). Throws for tasks whose
// constraints are not implemented yet, naming them.
std::unique_ptr<Problem> make_problem(const Scene& scene);

}  // namespace dgcs
