// libFuzzer target for the scene loader (docs/fuzzing.md). Any input may be refused, but only
// with a dgcs::Error whose message is valid UTF-8 and starts with a field path or "JSON syntax
// error"; any other exception, crash, leak or undefined behaviour is a bug. An accepted input
// must survive the round trip: written back and read again, it gives the same text.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "dgcs/error.h"
#include "dgcs/io/scene_json.h"

namespace {

[[noreturn]] void bug(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_scene_loader: %s: %s\n", what, detail.c_str());
  std::abort();
}

void check_message(const std::string& m) {
  if (m.empty()) bug("empty error message", m);
  (void)nlohmann::json(m).dump();  // throws (a bug: uncaught) on invalid UTF-8
  // "PATH: reason" or "JSON syntax error at byte N ...": the path part has no spaces unless quoted.
  if (m.rfind("JSON syntax error at byte ", 0) == 0) return;
  const std::size_t colon = m.find(": ");
  if (colon == std::string::npos || colon == 0) bug("error message without a path", m);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  dgcs::Scene scene;
  try {
    scene = dgcs::parse_scene_json(text);
  } catch (const dgcs::Error& e) {
    check_message(e.what());
    return 0;
  }
  const std::string once = dgcs::scene_to_json(scene);       // must not throw for an accepted scene
  const dgcs::Scene again = dgcs::parse_scene_json(once);    // must be accepted
  if (dgcs::scene_to_json(again) != once) bug("round trip changed the scene", once);
  return 0;
}
