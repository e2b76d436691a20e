// The checks shared by every backend's Backend::prepare (backend.h).
#include <string>

#include "dgcs/backend.h"
#include "dgcs/error.h"

namespace dgcs {

void check_batch_problems(const std::vector<const Problem*>& problems, const char* backend) {
  const std::string who = std::string(backend) + " backend: prepare";
  if (problems.empty()) throw Error(who + ": no problems given");
  for (size_t i = 0; i < problems.size(); ++i)
    if (!problems[i]) throw Error(who + ": problem " + std::to_string(i) + " is null");
  const Problem& p0 = *problems[0];
  for (size_t i = 1; i < problems.size(); ++i) {
    const Problem& p = *problems[i];
    if (p.task() != p0.task())
      throw Error(who + ": mixed tasks (problem 0 is " + p0.task() + ", problem " + std::to_string(i) + " is " +
                  p.task() + "): one batch holds one task");
    if (p.num_variables() != p0.num_variables())
      throw Error(who + ": problem " + std::to_string(i) + " has " + std::to_string(p.num_variables()) +
                  " variables, problem 0 has " + std::to_string(p0.num_variables()));
  }
}

}  // namespace dgcs
