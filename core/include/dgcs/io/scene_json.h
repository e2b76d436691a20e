// The scene file format (JSON; schema in docs/scene-format.md). Loading validates every field:
// a malformed, incomplete, out-of-range or non-finite file is refused with a dgcs::Error whose
// message names the field (e.g. "obstacles[2].size[1]: must be > 0, got -0.1"), and nothing
// is half-loaded.
#pragma once

#include <string>

#include "dgcs/scene.h"

namespace dgcs {

Scene parse_scene_json(const std::string& text);   // throws dgcs::Error
std::string scene_to_json(const Scene& scene);      // pretty-printed, round-trips exactly
Scene load_scene(const std::string& path);          // read_file + parse (path in the message)
void save_scene(const std::string& path, const Scene& scene);  // atomic (temp file + rename)

}  // namespace dgcs
