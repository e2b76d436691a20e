// The one exception type of dgcs: a message that says what is wrong and where.
#pragma once

#include <stdexcept>
#include <string>

namespace dgcs {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// Throws dgcs::Error with file:line when `cond` is false. For argument checks of public functions.
#define DGCS_CHECK(cond, msg)                                                                   \
  do {                                                                                          \
    if (!(cond)) throw ::dgcs::Error(std::string(msg) + " (" + __FILE__ + ":" + std::to_string(__LINE__) + ")"); \
  } while (0)

}  // namespace dgcs
