// The optional "trained_steps" metadata of the joint and factored checkpoints (private to core/src).
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

namespace dgcs::nn {

// trained_steps is optional (files written before it have none: a stripped one then reads as 0)
// and equals training_state.iteration where both are there. Sets *iteration from it; returns ""
// when it is absent or valid, else what is wrong (for the loader to prefix and throw).
inline std::string read_trained_steps(const std::map<std::string, std::string>& metadata, bool has_training_state,
                                      std::int64_t* iteration) {
  const auto ts = metadata.find("trained_steps");
  if (ts == metadata.end()) return "";
  const std::string& v = ts->second;
  if (v.empty() || v.size() > 16 || v.find_first_not_of("0123456789") != std::string::npos)
    return "metadata.trained_steps is " + nlohmann::json(v).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) +
           ", expected a non-negative integer";
  const std::int64_t steps = std::stoll(v);
  if (has_training_state && steps != *iteration)
    return "metadata.trained_steps is " + v + " but metadata.training_state.iteration is " + std::to_string(*iteration);
  *iteration = steps;
  return "";
}

}  // namespace dgcs::nn
