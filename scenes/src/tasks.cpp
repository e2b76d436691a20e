#include "dgcs/scenes/tasks.h"

#include <algorithm>

#include "dgcs/error.h"
#include "dgcs/problem/pick_place_problem.h"

namespace dgcs {

const std::vector<std::string>& known_tasks() {
  static const std::vector<std::string> tasks = {"pick-place", "assembly", "handover"};
  return tasks;
}

void require_known_task(const std::string& task) {
  const auto& t = known_tasks();
  if (std::find(t.begin(), t.end(), task) != t.end()) return;
  std::string list;
  for (const auto& k : t) list += (list.empty() ? "" : ", ") + k;
  throw Error("unknown task '" + task + "' (known tasks: " + list + ")");
}

std::unique_ptr<Problem> make_problem(const Scene& scene) {
  require_known_task(scene.task);
  if (scene.task == "pick-place") return std::make_unique<PickPlaceProblem>(scene);
  throw Error("the constraints of task '" + scene.task + "' are not implemented yet (pick-place is)");
}

}  // namespace dgcs
