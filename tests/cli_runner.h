// Runs the `dgcs` program of this build (DGCS_CLI) as a user would, for the CLI tests. The
// environment variable DGCS_CLI, where set, names another copy of it (a build tree copied to the
// GPU machine: bench/gpu_session.sh).
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "dgcs/io/atomic_file.h"

namespace dgcs::test {

struct CliRun {
  int status;       // the exit status (-1 when killed by a signal)
  std::string out;  // stdout and stderr together
};

// `args` is appended to the program's path as shell words (quote paths yourself).
inline CliRun run_cli(const std::string& args) {
  static int counter = 0;
  const std::filesystem::path out = std::filesystem::temp_directory_path() /
                                    ("dgcs_cli_" + std::to_string(getpid()) + "_" + std::to_string(counter++) + ".txt");
  const char* env = std::getenv("DGCS_CLI");
  const std::string program = env && *env ? env : DGCS_CLI;
  const std::string cmd = "'" + program + "' " + args + " > '" + out.string() + "' 2>&1";
  const int st = std::system(cmd.c_str());
  CliRun r{WIFEXITED(st) ? WEXITSTATUS(st) : -1, dgcs::read_file(out.string())};
  std::filesystem::remove(out);
  return r;
}

}  // namespace dgcs::test
