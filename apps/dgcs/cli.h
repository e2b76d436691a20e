// The `dgcs` program's small command-line toolkit: a registry of subcommands (each cmd_*.cpp
// registers itself) and a strict argument parser (unknown options are refused by name).
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace dgcs::cli {

struct Command {
  std::string name;
  std::string summary;  // one line, shown by `dgcs --help`
  std::string usage;    // shown by `dgcs NAME --help` and on a usage error
  std::function<int(const std::vector<std::string>& args)> run;
};

// Registers a subcommand; call from a static initializer in the command's own file.
bool register_command(Command cmd);
const std::map<std::string, Command>& commands();

// A usage error: main() prints it with the command's usage and exits with 2.
struct UsageError {
  std::string message;
};

// Parses `args` against the options a command declares. `value_options` take one value
// (`--out F` or `--out=F`); `flags` take none. Everything else is positional.
class Args {
 public:
  Args(const std::vector<std::string>& args, const std::set<std::string>& value_options,
       const std::set<std::string>& flags = {});
  bool flag(const std::string& name) const { return flags_.count(name) > 0; }
  std::optional<std::string> get(const std::string& name) const;
  std::string require(const std::string& name) const;  // UsageError when absent
  const std::vector<std::string>& positional() const { return positional_; }
  void expect_positional(size_t n, const std::string& what) const;  // UsageError unless exactly n

 private:
  std::map<std::string, std::string> values_;
  std::set<std::string> flags_;
  std::vector<std::string> positional_;
};

// Numbers from the command line, refused unless the whole text is a finite number.
double parse_double(const std::string& text, const std::string& what);
long long parse_int(const std::string& text, const std::string& what);
std::vector<double> parse_double_list(const std::string& text, const std::string& what);

}  // namespace dgcs::cli
