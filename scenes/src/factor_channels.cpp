#include "dgcs/scenes/factor_channels.h"

#include <map>
#include <utility>

#include "dgcs/error.h"

namespace dgcs {

std::vector<int> factor_tau_channels(const std::string& task, const std::string& variable) {
  // depth 0 everywhere: heights of the table, the objects and the obstacles under each pixel
  static const std::map<std::pair<std::string, std::string>, std::vector<int>> table = {
      // pick-place: placement near the goal and clear of obstacles; the grasp from the object's
      // footprint and height; the pick where the object stands; the place at the goal
      {{"pick-place", "p"}, {0, 2, 3}},
      {{"pick-place", "t"}, {0, 1}},
      {{"pick-place", "q1"}, {0, 1, 3}},
      {{"pick-place", "q2"}, {0, 2, 3}},
      // handover: A picks at the object (1), B places at the goal (2); the handover in between
      {{"handover", "p_h"}, {0, 1, 2, 3}},
      {{"handover", "p"}, {0, 2, 3}},
      {{"handover", "r_a"}, {0, 1, 3}},
      {{"handover", "r_b"}, {0, 2, 3}},
      {{"handover", "t_a"}, {0, 1}},
      {{"handover", "t_b"}, {0, 1}},
      {{"handover", "q_a1"}, {0, 1, 3}},
      {{"handover", "q_a2"}, {0, 3}},
      {{"handover", "q_b2"}, {0, 3}},
      {{"handover", "q_b3"}, {0, 2, 3}},
      // assembly: A takes object 1 (channel 1), B object 2 (channel 2); the assembly anywhere
      {{"assembly", "p_1"}, {0, 1, 2, 3}},
      {{"assembly", "p_2"}, {0, 1, 2, 3}},
      {{"assembly", "r_a"}, {0, 1, 3}},
      {{"assembly", "r_b"}, {0, 2, 3}},
      {{"assembly", "t_a"}, {0, 1}},
      {{"assembly", "t_b"}, {0, 2}},
      {{"assembly", "q_a1"}, {0, 1, 3}},
      {{"assembly", "q_b1"}, {0, 2, 3}},
      {{"assembly", "q_a2"}, {0, 3}},
      {{"assembly", "q_b2"}, {0, 3}},
  };
  auto it = table.find({task, variable});
  if (it == table.end())
    throw Error("factored model: no tau channels listed for variable '" + variable + "' of task '" + task +
                "' (scenes/src/factor_channels.cpp)");
  return it->second;
}

}  // namespace dgcs
