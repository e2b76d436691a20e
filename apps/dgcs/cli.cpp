#include "cli.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace dgcs::cli {

static std::map<std::string, Command>& registry() {
  static std::map<std::string, Command> r;
  return r;
}

bool register_command(Command cmd) {
  registry()[cmd.name] = std::move(cmd);
  return true;
}

const std::map<std::string, Command>& commands() { return registry(); }

Args::Args(const std::vector<std::string>& args, const std::set<std::string>& value_options,
           const std::set<std::string>& flags) {
  bool only_positional = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (only_positional || a.size() < 3 || a.compare(0, 2, "--") != 0) {
      if (a == "--") { only_positional = true; continue; }
      positional_.push_back(a);
      continue;
    }
    std::string name = a.substr(2), value;
    const size_t eq = name.find('=');
    const bool inline_value = eq != std::string::npos;
    if (inline_value) { value = name.substr(eq + 1); name = name.substr(0, eq); }
    if (flags.count(name)) {
      if (inline_value) throw UsageError{"option --" + name + " takes no value"};
      flags_.insert(name);
    } else if (value_options.count(name)) {
      if (!inline_value) {
        if (i + 1 >= args.size()) throw UsageError{"option --" + name + " needs a value"};
        value = args[++i];
      }
      if (values_.count(name)) throw UsageError{"option --" + name + " given twice"};
      values_[name] = value;
    } else {
      throw UsageError{"unknown option --" + name};
    }
  }
}

std::optional<std::string> Args::get(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

std::string Args::require(const std::string& name) const {
  auto v = get(name);
  if (!v) throw UsageError{"missing option --" + name};
  return *v;
}

void Args::expect_positional(size_t n, const std::string& what) const {
  if (positional_.size() != n)
    throw UsageError{"expected " + what + " (" + std::to_string(n) + " argument" + (n == 1 ? "" : "s") +
                     "), got " + std::to_string(positional_.size())};
}

double parse_double(const std::string& text, const std::string& what) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v))
    throw UsageError{what + ": '" + text + "' is not a finite number"};
  return v;
}

long long parse_int(const std::string& text, const std::string& what) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE)
    throw UsageError{what + ": '" + text + "' is not an integer"};
  return v;
}

std::vector<double> parse_double_list(const std::string& text, const std::string& what) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  int i = 0;
  while (std::getline(ss, item, ',')) out.push_back(parse_double(item, what + "[" + std::to_string(i++) + "]"));
  if (!text.empty() && text.back() == ',') throw UsageError{what + ": trailing comma"};
  return out;
}

}  // namespace dgcs::cli
