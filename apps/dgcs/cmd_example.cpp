// `dgcs example --out-scene S.json --out-x X.json`: a hand-made Pick-and-Place scene and an
// exact solution of it (a sanity check of the constraint model: `dgcs check S.json X.json`).
#include <iostream>

#include "cli.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/io/variables_json.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/scenes/pick_place_example.h"

namespace {

int run_example(const std::vector<std::string>& argv) {
  using namespace dgcs;
  cli::Args args(argv, {"out-scene", "out-x"});
  args.expect_positional(0, "no positional arguments");
  const std::string scene_path = args.require("out-scene"), x_path = args.require("out-x");
  const PickPlaceExample ex = make_pick_place_example();
  const PickPlaceProblem problem(ex.scene);
  save_scene(scene_path, ex.scene);
  write_file_atomic(x_path, variables_to_json(problem, ex.x.data()));
  std::cout << "wrote " << scene_path << " and its exact solution " << x_path << "\n";
  return 0;
}

const bool registered = dgcs::cli::register_command(
    {"example", "a hand-made pick-place scene with an exact solution",
     "dgcs example --out-scene SCENE.json --out-x VARIABLES.json", run_example});

}  // namespace
