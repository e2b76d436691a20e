#include "dgcs/problem/sampling_order.h"

#include <algorithm>
#include <map>
#include <set>
#include <sstream>

#include "dgcs/error.h"

namespace dgcs {

namespace {

std::string known_variables(const Problem& P) {
  std::string s;
  for (const VariableInfo& v : P.variables()) s += (s.empty() ? "" : ", ") + v.name;
  return s;
}

}  // namespace

std::string sampling_order_text(const std::vector<Factor>& order) {
  std::string s;
  for (const Factor& f : order) {
    s += (s.empty() ? "" : ", ") + f.variable;
    for (std::size_t k = 0; k < f.parents.size(); ++k) s += (k ? "," : "|") + f.parents[k];
  }
  return s;
}

void check_sampling_order(const Problem& P, const std::vector<Factor>& order) {
  const std::string where = "sampling order (" + sampling_order_text(order) + ") of the " + P.task() + " problem: ";
  std::map<std::string, int> at;  // variable -> position
  for (const Factor& f : order) {
    bool known = false;
    for (const VariableInfo& v : P.variables()) known = known || v.name == f.variable;
    if (!known) throw Error(where + "'" + f.variable + "' is not a variable (known: " + known_variables(P) + ")");
    if (at.count(f.variable)) throw Error(where + "'" + f.variable + "' appears twice");
    std::set<std::string> seen;
    for (const std::string& p : f.parents) {
      if (!at.count(p)) throw Error(where + "'" + f.variable + "' has the parent '" + p + "', which is not sampled before it");
      if (!seen.insert(p).second) throw Error(where + "'" + f.variable + "' names the parent '" + p + "' twice");
    }
    at.emplace(f.variable, int(at.size()));
  }
  for (const VariableInfo& v : P.variables())
    if (!at.count(v.name)) throw Error(where + "'" + v.name + "' is not sampled");
  for (const BlockInfo& b : P.blocks()) {
    int last = -1;
    for (int v : b.vars) last = std::max(last, at.at(P.variables().at(std::size_t(v)).name));
    if (last < 0) continue;
    const Factor& f = order[std::size_t(last)];
    for (int v : b.vars) {
      const std::string& n = P.variables()[std::size_t(v)].name;
      if (n != f.variable && std::find(f.parents.begin(), f.parents.end(), n) == f.parents.end())
        throw Error(where + "block " + b.name + " is completed by '" + f.variable + "' but needs '" + n +
                    "', which is not among its parents");
    }
  }
}

std::vector<Factor> parse_sampling_order(const Problem& P, const std::string& text) {
  std::vector<std::string> names;
  if (!text.empty() && text.back() == ',')
    throw Error("sampling order '" + text + "': an empty entry at the end (expected v1,v2,... of: " + known_variables(P) + ")");
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto a = item.find_first_not_of(" \t"), z = item.find_last_not_of(" \t");
    if (a == std::string::npos) throw Error("sampling order '" + text + "': an empty entry (expected v1,v2,... of: " + known_variables(P) + ")");
    names.push_back(item.substr(a, z - a + 1));
  }
  if (names.empty()) throw Error("sampling order: empty (expected v1,v2,... of: " + known_variables(P) + ")");
  std::map<std::string, int> at;
  for (const std::string& n : names) {
    bool known = false;
    for (const VariableInfo& v : P.variables()) known = known || v.name == n;
    if (!known) throw Error("sampling order '" + text + "': '" + n + "' is not a variable of the " + P.task() + " problem (known: " + known_variables(P) + ")");
    if (!at.emplace(n, int(at.size())).second) throw Error("sampling order '" + text + "': '" + n + "' appears twice");
  }
  std::vector<std::set<int>> need(names.size());  // positions each variable's blocks need
  for (const BlockInfo& b : P.blocks()) {
    std::vector<int> pos;
    for (int v : b.vars) {
      auto it = at.find(P.variables().at(std::size_t(v)).name);
      if (it == at.end()) break;
      pos.push_back(it->second);
    }
    if (pos.size() != b.vars.size() || pos.empty()) continue;  // a missing variable: check_sampling_order names it
    const int last = *std::max_element(pos.begin(), pos.end());
    for (int p : pos)
      if (p != last) need[std::size_t(last)].insert(p);
  }
  std::vector<Factor> order;
  for (std::size_t k = 0; k < names.size(); ++k) {
    Factor f{names[k], {}};
    for (auto it = need[k].rbegin(); it != need[k].rend(); ++it) f.parents.push_back(names[std::size_t(*it)]);
    order.push_back(std::move(f));
  }
  check_sampling_order(P, order);
  return order;
}

}  // namespace dgcs
