// A picture of a scene that a person reads at a glance: a colour top view of the table (same
// orientation as tau: +x up, +y left, the robot at the bottom) with a legend and a scale bar,
// and below it the four channels of tau side by side. Later code draws over the top view
// (robot collision spheres, grasps, samples) before saving. OpenCV stays inside (pimpl).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dgcs/math/se3.h"
#include "dgcs/scene.h"
#include "dgcs/scenes/tau.h"

namespace dgcs {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

struct ScenePictureOptions {
  double px_per_m = 400;   // top-view scale: 4 px/cm, 320 x 640 px for the 0.8 m x 1.6 m table
  int tau_zoom = 2;        // each tau pixel drawn as tau_zoom x tau_zoom picture pixels (1..8)
  std::string title;       // default: "<task>   seed <seed>" and the scene's counts
  TauCamera camera;        // tau's camera, for the channels shown
};

class ScenePicture {
 public:
  // Draws the scene and its tau. Throws dgcs::Error on non-finite geometry or bad options.
  explicit ScenePicture(const Scene& scene, const ScenePictureOptions& options = {});
  ~ScenePicture();
  ScenePicture(ScenePicture&&) noexcept;
  ScenePicture& operator=(ScenePicture&&) noexcept;

  int width() const;
  int height() const;

  // Drawing over the top view, in world coordinates (z is ignored: what is drawn later covers
  // what was drawn before, so draw low things first). alpha in [0, 1]: 1 opaque.
  // A sphere: a disc of its radius at its (x, y), outlined in a darker shade.
  void draw_sphere_top(const Vec3d& p_W, double radius, Rgb color, double alpha = 1.0);
  // A box: its footprint (as tau sees it), filled, outlined in a darker shade.
  void draw_box_top(const Box& box, Rgb color, double alpha = 1.0);
  void draw_box_top(const Posed& X_WB, const Vec3d& size, Rgb color, double alpha = 1.0);
  // A segment of the given width (m); a thin line for width 0.
  void draw_segment_top(const Vec3d& a_W, const Vec3d& b_W, Rgb color, double width_m = 0.0, double alpha = 1.0);
  // A short text whose centre is at p_W's (x, y).
  void draw_text_top(const Vec3d& p_W, const std::string& text, Rgb color);
  // One more line of text in the legend column (below the legend), e.g. a sample's score.
  void add_note(const std::string& line);

  // Where a world point lands in the picture: {column, row}, continuous (integer values are
  // pixel centres). Points off the table's view may land outside the top view.
  std::array<double, 2> top_view_pixel(const Vec3d& p_W) const;
  // The top view's rectangle in the picture: {left column, top row, width, height}.
  std::array<int, 4> top_view_rect() const;

  std::vector<std::uint8_t> rgb() const;  // height x width x 3, row-major, RGB
  std::string encode_png() const;
  void save_png(const std::string& path) const;  // atomic

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dgcs
