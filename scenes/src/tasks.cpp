#include "dgcs/scenes/tasks.h"

#include <algorithm>

#include "dgcs/error.h"
#include "dgcs/scenes/assembly_task.h"
#include "dgcs/scenes/handover_task.h"
#include "dgcs/scenes/pick_place_task.h"
#include "dgcs/scenes/task.h"

namespace dgcs {

namespace {
// Every task's TaskSpec, in the order of known_tasks(); nullptr where it is not implemented.
const TaskSpec* spec_of(const std::string& task) {
  if (task == "pick-place") return &pick_place_task();
  if (task == "assembly") return &assembly_task();
  if (task == "handover") return &handover_task();
  return nullptr;
}
}  // namespace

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

const TaskSpec& task_spec(const std::string& name) {
  require_known_task(name);
  if (const TaskSpec* s = spec_of(name)) return *s;
  throw Error("task '" + name + "' is not implemented yet");
}

std::unique_ptr<Problem> make_problem(const Scene& scene) { return task_spec(scene.task).make_problem(scene); }

}  // namespace dgcs
