// Solutions read from a .npz or .json file (solutions_file.h).
#include "dgcs/io/solutions_file.h"

#include <cmath>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"

namespace dgcs {

std::vector<std::vector<double>> load_solutions(const std::string& path, int dim) {
  std::vector<std::vector<double>> rows;
  const bool is_json = path.size() >= 5 && path.compare(path.size() - 5, 5, ".json") == 0;
  if (is_json) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(read_file(path));
    } catch (const nlohmann::json::exception& e) {
      throw Error(path + ": not valid JSON: " + e.what());
    }
    if (!j.is_array()) throw Error(path + ": expected a list of solutions (lists of numbers)");
    for (size_t r = 0; r < j.size(); ++r) {
      if (!j[r].is_array()) throw Error(path + ": solution " + std::to_string(r) + " is not a list");
      std::vector<double> x;
      for (const auto& v : j[r]) {
        if (!v.is_number() || !std::isfinite(v.get<double>()))
          throw Error(path + ": solution " + std::to_string(r) + " holds a non-number");
        x.push_back(v.get<double>());
      }
      if (dim >= 0 && x.size() != size_t(dim))
        throw Error(path + ": solution " + std::to_string(r) + " has " + std::to_string(x.size()) + " values, the problem has " +
                    std::to_string(dim) + " variables");
      rows.push_back(std::move(x));
    }
  } else {
    const NpzFile f = read_npz(path);
    if (!f.find("x")) throw Error(path + ": no entry 'x' (expected the output of `dgcs solve`)");
    std::vector<std::size_t> shape;
    const std::vector<double> xv = npz_values<double>(f, "x", {kNpyAnyExtent, kNpyAnyExtent}, &shape);
    const std::vector<std::uint8_t> feas =
        f.find("feasible") ? npz_values<std::uint8_t>(f, "feasible", {std::int64_t(shape[0])}) : std::vector<std::uint8_t>(shape[0], 1);
    const size_t n = shape[1];
    if (dim >= 0 && n != size_t(dim))
      throw Error(path + ": entry 'x' holds solutions of " + std::to_string(n) + " values, the problem has " + std::to_string(dim) +
                  " variables");
    for (size_t r = 0; r < shape[0]; ++r)
      if (feas[r]) rows.emplace_back(xv.begin() + long(r * n), xv.begin() + long((r + 1) * n));
  }
  if (rows.empty()) throw Error(path + ": holds no (feasible) solution");
  return rows;
}

}  // namespace dgcs
