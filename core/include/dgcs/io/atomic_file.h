// Files are written whole or not at all: to a temporary file beside the target, flushed to
// disk, then renamed over it. A reader never sees a half-written file.
#pragma once

#include <string>

namespace dgcs {

// Writes `bytes` to `path` atomically. Throws dgcs::Error naming the path on failure; the
// target is then untouched and no temporary file is left behind.
void write_file_atomic(const std::string& path, const std::string& bytes);

// Reads a whole file. Throws dgcs::Error naming the path when it cannot be read.
std::string read_file(const std::string& path);

}  // namespace dgcs
