// Solutions read from a file, as the Rand Data seeder (dgcs/projection/seeders.h), `dgcs check`
// and `dgcs render` take them: a `dgcs solve` / `dgcs sample` .npz (docs/solve-format.md: the
// rows of "x" whose "feasible" flag is set), or a .json file holding a list of lists of numbers.
#pragma once

#include <string>
#include <vector>

namespace dgcs {

// Throws dgcs::Error naming the path and the problem (missing entry, wrong dtype or shape,
// compressed npz, a non-finite value in JSON, no feasible row, ...). With `dim` >= 0, every
// solution must have `dim` values (the problem's variables; dgcs::Error otherwise).
std::vector<std::vector<double>> load_solutions(const std::string& path, int dim = -1);

}  // namespace dgcs
