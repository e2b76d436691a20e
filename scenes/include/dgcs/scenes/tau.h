// The problem parameter tau (paper, section 6.1): a 4 x 64 x 128 float32 image of the scene seen
// by a fixed orthographic camera looking straight down at the table (docs/tau.md):
//   channel 0  depth: camera height minus the height of the highest surface under the pixel (m)
//   channel 1  mask of the object's initial pose (objects[0]'s footprint), 0 or 1
//   channel 2  mask of the goal region (goals[0]'s rectangle), 0 or 1; in assembly scenes (no
//              goal region) the footprint of objects[1], the second object, instead
//   channel 3  mask of the obstacles (the union of their footprints), 0 or 1
// Layout: channel-major [c][row][col], row-major within a channel (numpy shape (4, 64, 128)).
// Image orientation: row i looks at x = x_top - (i + 0.5) s, column j at y = y_left - (j + 0.5) s,
// so +x points up, +y points left and the robot (at -x) is at the bottom, as a camera above the
// table sees it.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "dgcs/scene.h"

namespace dgcs {

// The camera of tau. The defaults frame the standard 0.8 m x 1.6 m table exactly.
struct TauCamera {
  double height = 1.0;         // above the table top (z = 0), m; depth of the bare table
  double pixel_size = 0.0125;  // side of a square pixel on the table, m
  double x_top = 0.4;          // world x of the image's top edge (the upper border of row 0), m
  double y_left = 0.8;         // world y of the image's left edge (the left border of column 0), m
  void validate() const;       // throws dgcs::Error unless all are finite and height, pixel_size > 0
};

struct Tau {
  static constexpr int kChannels = 4, kHeight = 64, kWidth = 128;
  static constexpr std::size_t kSize = std::size_t(kChannels) * kHeight * kWidth;
  enum Channel { kDepth = 0, kObjectMask = 1, kGoalMask = 2, kObstacleMask = 3 };

  std::vector<float> data = std::vector<float>(kSize, 0.0f);

  static constexpr std::size_t index(int c, int i, int j) {
    return (std::size_t(c) * kHeight + std::size_t(i)) * kWidth + std::size_t(j);
  }
  float at(int c, int i, int j) const { return data[index(c, i, j)]; }
  float& at(int c, int i, int j) { return data[index(c, i, j)]; }
};

// World <-> image. Continuous pixel coordinates: integer values are pixel centres, so pixel
// (i, j) covers row in [i - 0.5, i + 0.5) and col in [j - 0.5, j + 0.5).
struct PixelCoord {
  double row, col;
};
PixelCoord world_to_pixel(const TauCamera& cam, double x_W, double y_W);
std::array<double, 2> pixel_to_world(const TauCamera& cam, double row, double col);  // {x_W, y_W}
// The pixel that (x_W, y_W) falls in; false (row, col untouched) when it is outside the image.
bool world_to_pixel_index(const TauCamera& cam, double x_W, double y_W, int* row, int* col);

// A box as the camera sees it. Its footprint: the convex hull of its 8 corners projected onto
// the table plane, in the world's xy, counter-clockwise. Its top: the highest corner's z. Both
// are exact for upright boxes (the scene sampler's); a tilted box's top is not flat, and tau
// draws it as a flat top at its highest corner over its whole footprint (an over-estimate of its
// height). Throws dgcs::Error on a non-finite or zero quaternion, position or size.
std::vector<std::array<double, 2>> box_footprint_xy(const Box& box);
double box_top_z(const Box& box);
// The goal region's rectangle in the world's xy (4 corners, counter-clockwise).
std::vector<std::array<double, 2>> goal_footprint_xy(const GoalRegion& goal);

// Renders tau. Depth sees the table top and every obstacle and object (not the robots); pixels
// beyond the table's edge read as the table plane. A scene without an object or a goal gets
// an empty mask there. Throws dgcs::Error (naming the box) on non-finite geometry.
Tau render_tau(const Scene& scene, const TauCamera& cam = {});
// The same, into out[Tau::kSize] (channel-major as Tau::data).
void render_tau_into(const Scene& scene, float* out, const TauCamera& cam = {});
// scenes.size() renderings into out: batch x 4 x 64 x 128, row-major.
void render_tau_batch(const std::vector<Scene>& scenes, float* out, const TauCamera& cam = {});

}  // namespace dgcs
