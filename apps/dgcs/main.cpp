// dgcs: sample diverse, exact solutions of robot manipulation problems.
// Subcommands register themselves (cmd_*.cpp); this file only dispatches and reports errors.
#include <exception>
#include <iostream>

#include "cli.h"
#include "dgcs/error.h"

int main(int argc, char** argv) {
  using namespace dgcs::cli;
  const auto& cmds = commands();
  auto print_help = [&](std::ostream& os) {
    os << "usage: dgcs COMMAND [ARGS]\n\ncommands:\n";
    for (const auto& [name, c] : cmds) os << "  " << name << std::string(name.size() < 10 ? 10 - name.size() : 1, ' ') << c.summary << "\n";
    os << "\n`dgcs COMMAND --help` shows a command's usage.\n";
  };
  if (argc < 2) { print_help(std::cerr); return 2; }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") { print_help(std::cout); return 0; }
  auto it = cmds.find(name);
  if (it == cmds.end()) {
    std::cerr << "dgcs: unknown command '" << name << "'\n";
    print_help(std::cerr);
    return 2;
  }
  std::vector<std::string> args(argv + 2, argv + argc);
  for (const auto& a : args)
    if (a == "--help" || a == "-h") { std::cout << "usage: " << it->second.usage << "\n"; return 0; }
  try {
    return it->second.run(args);
  } catch (const UsageError& e) {
    std::cerr << "dgcs " << name << ": " << e.message << "\nusage: " << it->second.usage << "\n";
    return 2;
  } catch (const dgcs::Error& e) {
    std::cerr << "dgcs " << name << ": error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "dgcs " << name << ": unexpected error: " << e.what() << "\n";
    return 1;
  }
}
