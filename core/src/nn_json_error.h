// The message of a failed JSON parse, shared by the nn file readers (private to core/src).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace dgcs::nn {

// Where a JSON text failed to parse: "JSON syntax error at byte N", or a number too large to hold.
inline std::string json_error(const nlohmann::json::exception& e) {
  if (const auto* p = dynamic_cast<const nlohmann::json::parse_error*>(&e))
    return "JSON syntax error at byte " + std::to_string(p->byte);
  return "JSON error: a number out of range";
}

}  // namespace dgcs::nn
