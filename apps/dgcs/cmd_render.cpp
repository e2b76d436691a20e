// `dgcs render F.json --out F.png [--tau-out T.npy]`: a picture of a scene (top view, legend and
// the four channels of tau), and optionally tau itself as a float32 .npy of shape (4, 64, 128).
#include <iostream>
#include <string>
#include <vector>

#include "cli.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/scenes/scene_picture.h"
#include "dgcs/scenes/tau.h"

namespace {

int render(const std::vector<std::string>& args) {
  const dgcs::cli::Args a(args, {"out", "tau-out"});
  a.expect_positional(1, "a scene file");
  const std::string scene_path = a.positional()[0];
  const std::string out = a.require("out");
  const auto tau_out = a.get("tau-out");

  const dgcs::Scene scene = dgcs::load_scene(scene_path);  // dgcs::Error: main prints it, exit 1
  const dgcs::ScenePicture picture(scene);
  picture.save_png(out);
  std::cout << "wrote " << out << " (" << picture.width() << " x " << picture.height() << ")";
  if (tau_out) {
    const dgcs::Tau tau = dgcs::render_tau(scene);
    dgcs::save_npy(*tau_out, {std::size_t(dgcs::Tau::kChannels), std::size_t(dgcs::Tau::kHeight), std::size_t(dgcs::Tau::kWidth)},
                   tau.data.data());
    std::cout << ", " << *tau_out << " (tau, float32, shape (4, 64, 128))";
  }
  std::cout << "\n";
  return 0;
}

const bool registered = dgcs::cli::register_command(
    {"render", "draw a scene: top view and tau's channels (PNG), optionally tau as .npy",
     "dgcs render SCENE.json --out PICTURE.png [--tau-out TAU.npy]\n"
     "  Draws the scene seen from above (table, obstacles shaded by height, object, goal region,\n"
     "  robot base) with a legend and a 10 cm scale bar, and below it the four channels of tau\n"
     "  (depth, object mask, goal mask, obstacle mask; docs/tau.md). --tau-out also writes tau as a\n"
     "  float32 .npy of shape (4, 64, 128), channel-major.",
     render});

}  // namespace
