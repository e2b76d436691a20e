#include "dgcs/io/variables_json.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "dgcs/error.h"

namespace dgcs {

using nlohmann::json;

std::vector<double> parse_variables_json(const std::string& text, const Problem& problem) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw Error(std::string("variables: not valid JSON (") + e.what() + ")");
  }
  if (!j.is_object()) throw Error("variables: the top level must be an object");
  static const std::set<std::string> keys = {"format", "version", "task", "variables"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!keys.count(it.key())) throw Error("variables: unknown key '" + it.key() + "'");
  if (!j.contains("format") || j["format"] != "dgcs-variables")
    throw Error("format: must be \"dgcs-variables\"");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<int>() != 1)
    throw Error("version: must be 1");
  if (!j.contains("task") || !j["task"].is_string()) throw Error("task: missing or not a string");
  if (j["task"].get<std::string>() != problem.task())
    throw Error("task: the variables are for '" + j["task"].get<std::string>() + "', the scene is " + problem.task());
  if (!j.contains("variables") || !j["variables"].is_object()) throw Error("variables: missing or not an object");
  const json& v = j["variables"];
  std::vector<double> x(problem.num_variables());
  std::set<std::string> seen;
  for (const auto& var : problem.variables()) {
    const std::string path = "variables." + var.name;
    if (!v.contains(var.name)) throw Error(path + ": missing");
    const json& a = v[var.name];
    if (!a.is_array() || int(a.size()) != var.size)
      throw Error(path + ": must be an array of " + std::to_string(var.size) + " numbers");
    for (int i = 0; i < var.size; ++i) {
      if (!a[i].is_number()) throw Error(path + "[" + std::to_string(i) + "]: not a number");
      const double d = a[i].get<double>();
      if (!std::isfinite(d)) throw Error(path + "[" + std::to_string(i) + "]: not finite");
      x[var.offset + i] = d;
    }
    seen.insert(var.name);
  }
  for (auto it = v.begin(); it != v.end(); ++it)
    if (!seen.count(it.key())) throw Error("variables." + it.key() + ": unknown variable of the " + problem.task() + " problem");
  return x;
}

std::string variables_to_json(const Problem& problem, const double* x) {
  json v = json::object();
  for (const auto& var : problem.variables()) v[var.name] = std::vector<double>(x + var.offset, x + var.offset + var.size);
  json j = {{"format", "dgcs-variables"}, {"version", 1}, {"task", problem.task()}, {"variables", v}};
  return j.dump(2) + "\n";
}

}  // namespace dgcs
