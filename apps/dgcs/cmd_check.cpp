// `dgcs check F.json X.json [--json] [--all] [--tol T]`: each constraint's violation for the
// given variable values. Exit 0 when feasible, 3 when not (1: bad input, 2: usage).
#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/io/variables_json.h"
#include "dgcs/io/solutions_file.h"
#include "dgcs/scenes/tasks.h"

namespace {

using namespace dgcs;

const char* type_name(ConstraintType t) { return t == ConstraintType::kEquality ? "eq" : "ineq"; }

int run_check(const std::vector<std::string>& argv) {
  cli::Args args(argv, {"tol", "row"}, {"json", "all"});
  args.expect_positional(2, "a scene file and a variables file");
  const double tol = args.get("tol") ? cli::parse_double(*args.get("tol"), "--tol") : kFeasibilityTolerance;
  if (tol < 0) throw cli::UsageError{"--tol must be >= 0"};
  const Scene scene = load_scene(args.positional()[0]);
  const auto problem = make_problem(scene);
  std::vector<double> x;
  const std::string& xpath = args.positional()[1];
  if (xpath.size() > 4 && xpath.compare(xpath.size() - 4, 4, ".npz") == 0) {
    // a `dgcs solve` output: its feasible rows, the one given by --row (default 0)
    const auto rows = load_solutions(xpath, problem->num_variables());
    const long long row = args.get("row") ? cli::parse_int(*args.get("row"), "--row") : 0;
    if (row < 0 || row >= (long long)rows.size())
      throw cli::UsageError{"--row " + std::to_string(row) + ": " + xpath + " has " + std::to_string(rows.size()) +
                            " feasible solutions"};
    x = rows[size_t(row)];
  } else {
    if (args.get("row")) throw cli::UsageError{"--row goes with a .npz of solutions"};
    try {
      x = parse_variables_json(read_file(xpath), *problem);
    } catch (const Error& e) {
      throw Error(xpath + ": " + e.what());
    }
  }
  const ViolationReport rep = check_violation(*problem, x.data());
  const bool feasible = rep.feasible(tol);

  if (args.flag("json")) {
    nlohmann::json j;
    j["feasible"] = feasible;
    j["tolerance"] = tol;
    j["max_equality_violation"] = rep.max_equality;
    j["max_inequality_violation"] = rep.max_inequality;
    j["max_bound_violation"] = rep.max_bound;
    for (const auto& b : rep.blocks)
      j["constraints"].push_back({{"name", b.name}, {"family", b.family}, {"type", type_name(b.type)}, {"rows", b.rows},
                                  {"max_violation", b.max_violation}, {"max_value", b.max_value}});
    for (size_t v = 0; v < problem->variables().size(); ++v)
      j["bounds"].push_back({{"variable", problem->variables()[v].name}, {"max_violation", rep.bound_violation[v]}});
    std::cout << j.dump(2) << "\n";
    return feasible ? 0 : 3;
  }

  // A line per constraint family (or per block with --all), then each violated block.
  struct Family { std::string type; int blocks = 0, rows = 0, violated = 0; double max = 0; };
  std::vector<std::string> order;
  std::map<std::string, Family> fam;
  for (const auto& b : rep.blocks) {
    if (!fam.count(b.family)) order.push_back(b.family);
    Family& f = fam[b.family];
    f.type = type_name(b.type);
    f.blocks++;
    f.rows += b.rows;
    f.violated += b.max_violation > tol;
    f.max = std::max(f.max, b.max_violation);
  }
  std::printf("%-44s %-5s %6s %14s  %s\n", "constraint", "type", "rows", "max violation", "");
  if (args.flag("all")) {
    for (const auto& b : rep.blocks)
      std::printf("%-44s %-5s %6d %14.3e  %s\n", b.name.c_str(), type_name(b.type), b.rows, b.max_violation,
                  b.max_violation > tol ? "VIOLATED" : "ok");
  } else {
    for (const auto& name : order) {
      const Family& f = fam[name];
      const std::string label = f.blocks > 1 ? name + " (" + std::to_string(f.blocks) + " pairs)" : name;
      std::printf("%-44s %-5s %6d %14.3e  %s\n", label.c_str(), f.type.c_str(), f.rows, f.max,
                  f.violated ? ("VIOLATED" + (f.blocks > 1 ? " x" + std::to_string(f.violated) : std::string())).c_str()
                             : "ok");
    }
  }
  for (size_t v = 0; v < problem->variables().size(); ++v) {
    const auto& var = problem->variables()[v];
    std::printf("%-44s %-5s %6d %14.3e  %s\n", ("bounds of " + var.name).c_str(), "bound", var.size,
                rep.bound_violation[v], rep.bound_violation[v] > tol ? "VIOLATED" : "ok");
  }
  if (!feasible && !args.flag("all")) {
    std::printf("\nviolated:\n");
    for (const auto& b : rep.blocks)
      if (b.max_violation > tol) std::printf("  %-42s %14.3e\n", b.name.c_str(), b.max_violation);
  }
  std::printf("\nmax violation: equality %.3e, inequality %.3e, bounds %.3e -> %s (tolerance %.1e)\n", rep.max_equality,
              rep.max_inequality, rep.max_bound, feasible ? "FEASIBLE" : "INFEASIBLE", tol);
  return feasible ? 0 : 3;
}

const bool registered = cli::register_command(
    {"check", "each constraint's violation of variable values in a scene",
     "dgcs check SCENE.json VARIABLES.json|SOLUTIONS.npz [--row I] [--json] [--all] [--tol T]\n"
     "  VARIABLES.json: see `dgcs example`; SOLUTIONS.npz: a `dgcs solve` output, its I-th feasible row\n"
     "  exit status: 0 feasible, 3 infeasible, 1 bad input, 2 usage error",
     run_check});

}  // namespace
