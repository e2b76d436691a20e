// tau (4 x 64 x 128: depth, object mask, goal mask, obstacle mask) and the scene picture:
// exact pixel counts for grid-aligned boxes, depth values, the image's orientation, rotated and
// tilted boxes against an exact per-pixel reference, the batch, errors; the picture's size,
// colours where the scene's things are, and its PNG file; `dgcs render`.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/png.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/scenes/scene_picture.h"
#include "dgcs/scenes/tau.h"

namespace {

namespace fs = std::filesystem;
using dgcs::Box;
using dgcs::Scene;
using dgcs::Tau;
using dgcs::TauCamera;

constexpr double kS = 0.0125;  // the default pixel size

Box upright(const std::string& name, double x, double y, double yaw, double sx, double sy, double sz) {
  Box b;
  b.name = name;
  b.pose.position = {x, y, sz / 2};
  b.pose.quat_wxyz = dgcs::quat_from_yaw(yaw);
  b.size = {sx, sy, sz};
  return b;
}

Scene table_scene() {
  Scene s;
  s.task = "pick-place";
  s.table = {"table", {{0, 0, -0.025}, {1, 0, 0, 0}}, {0.8, 1.6, 0.05}};
  s.robots = {{"panda", "panda", {{-0.35, 0, 0}, {1, 0, 0, 0}}, false}};
  return s;
}

int count(const Tau& t, int c) {
  int n = 0;
  for (int i = 0; i < Tau::kHeight; ++i)
    for (int j = 0; j < Tau::kWidth; ++j) n += t.at(c, i, j) != 0.0f;
  return n;
}

struct Bounds {
  int r0 = 1 << 20, r1 = -1, c0 = 1 << 20, c1 = -1;
};
Bounds bounds(const Tau& t, int c) {
  Bounds b;
  for (int i = 0; i < Tau::kHeight; ++i)
    for (int j = 0; j < Tau::kWidth; ++j)
      if (t.at(c, i, j) != 0.0f) {
        b.r0 = std::min(b.r0, i); b.r1 = std::max(b.r1, i);
        b.c0 = std::min(b.c0, j); b.c1 = std::max(b.c1, j);
      }
  return b;
}

// The exact reference: is the centre of pixel (i, j) inside the convex polygon?
bool centre_inside(const std::vector<std::array<double, 2>>& poly, const TauCamera& cam, int i, int j) {
  const auto w = dgcs::pixel_to_world(cam, i, j);
  double sign = 0;
  for (size_t k = 0; k < poly.size(); ++k) {
    const auto& a = poly[k];
    const auto& b = poly[(k + 1) % poly.size()];
    const double c = (b[0] - a[0]) * (w[1] - a[1]) - (b[1] - a[1]) * (w[0] - a[0]);
    if (c == 0) continue;
    if (sign == 0) sign = c;
    if ((c > 0) != (sign > 0)) return false;
  }
  return true;
}

// A small deterministic generator (the same numbers on every platform).
struct Lcg {
  std::uint64_t s;
  double next() {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return double(s >> 11) * (1.0 / 9007199254740992.0);
  }
};

fs::path temp_dir(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("dgcs_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(TauCamera, PixelCentresAndOrientation) {
  const TauCamera cam;
  auto w = dgcs::pixel_to_world(cam, 0, 0);
  EXPECT_NEAR(w[0], 0.4 - kS / 2, 1e-15);
  EXPECT_NEAR(w[1], 0.8 - kS / 2, 1e-15);
  w = dgcs::pixel_to_world(cam, 63, 127);
  EXPECT_NEAR(w[0], -0.4 + kS / 2, 1e-15);
  EXPECT_NEAR(w[1], -0.8 + kS / 2, 1e-15);
  const dgcs::PixelCoord p = dgcs::world_to_pixel(cam, 0.1234, -0.321);
  const auto back = dgcs::pixel_to_world(cam, p.row, p.col);
  EXPECT_NEAR(back[0], 0.1234, 1e-14);
  EXPECT_NEAR(back[1], -0.321, 1e-14);
  int i = -1, j = -1;
  ASSERT_TRUE(dgcs::world_to_pixel_index(cam, 0.3, 0.5, &i, &j));  // +x near the top, +y left
  EXPECT_LT(i, 32);
  EXPECT_LT(j, 64);
  ASSERT_TRUE(dgcs::world_to_pixel_index(cam, -0.345, 0.0, &i, &j));  // the robot: bottom, middle
  EXPECT_EQ(i, 59);
  EXPECT_TRUE(j == 63 || j == 64);
  ASSERT_TRUE(dgcs::world_to_pixel_index(cam, 0.4 - 1e-9, 0.8 - 1e-9, &i, &j));
  EXPECT_EQ(i, 0);
  EXPECT_EQ(j, 0);
  EXPECT_FALSE(dgcs::world_to_pixel_index(cam, 0.41, 0.0, &i, &j));
  EXPECT_FALSE(dgcs::world_to_pixel_index(cam, 0.0, -0.81, &i, &j));
  EXPECT_FALSE(dgcs::world_to_pixel_index(cam, NAN, 0.0, &i, &j));
}

TEST(TauRender, BareTable) {
  const Tau t = dgcs::render_tau(table_scene());
  ASSERT_EQ(t.data.size(), size_t(4 * 64 * 128));
  for (int i = 0; i < 64; ++i)
    for (int j = 0; j < 128; ++j) ASSERT_EQ(t.at(Tau::kDepth, i, j), 1.0f);
  for (int c = 1; c < 4; ++c) EXPECT_EQ(count(t, c), 0) << "channel " << c;
}

TEST(TauRender, LayoutIsChannelMajor) {
  Tau t;
  t.at(2, 3, 5) = 7.0f;
  EXPECT_EQ(t.data[(2 * 64 + 3) * 128 + 5], 7.0f);
  EXPECT_EQ(Tau::index(3, 63, 127), Tau::kSize - 1);
}

TEST(TauRender, GridAlignedBoxCoversExactPixels) {
  // 0.1 m (x) x 0.05 m (y), 0.12 m tall, centred on grid lines: 8 rows x 4 columns.
  for (auto [x, y] : {std::pair<double, double>{0.0, 0.0}, {0.1, -0.2}, {-0.25, 0.6375}}) {
    Scene s = table_scene();
    s.obstacles = {upright("o", x, y, 0.0, 0.1, 0.05, 0.12)};
    const Tau t = dgcs::render_tau(s);
    EXPECT_EQ(count(t, Tau::kObstacleMask), 32) << x << ", " << y;
    const Bounds b = bounds(t, Tau::kObstacleMask);
    EXPECT_EQ(b.r1 - b.r0 + 1, 8);
    EXPECT_EQ(b.c1 - b.c0 + 1, 4);
    const dgcs::PixelCoord centre = dgcs::world_to_pixel(TauCamera{}, x, y);
    EXPECT_DOUBLE_EQ((b.r0 + b.r1) / 2.0, centre.row);
    EXPECT_DOUBLE_EQ((b.c0 + b.c1) / 2.0, centre.col);
    for (int i = 0; i < 64; ++i)
      for (int j = 0; j < 128; ++j) {
        const bool in = i >= b.r0 && i <= b.r1 && j >= b.c0 && j <= b.c1;
        ASSERT_EQ(t.at(Tau::kObstacleMask, i, j), in ? 1.0f : 0.0f);
        ASSERT_FLOAT_EQ(t.at(Tau::kDepth, i, j), in ? float(1.0 - 0.12) : 1.0f) << i << ", " << j;
      }
    EXPECT_EQ(count(t, Tau::kObjectMask), 0);
    EXPECT_EQ(count(t, Tau::kGoalMask), 0);
  }
}

TEST(TauRender, EdgesThroughPixelCentresAreHalfOpen) {
  // Centred on a pixel centre, the box's edges run through pixel centres: still 8 x 4 pixels,
  // and two boxes that share an edge cover each pixel once.
  const double xc = 0.4 - 20.5 * kS, yc = 0.8 - 40.5 * kS;
  Scene s = table_scene();
  s.obstacles = {upright("a", xc, yc, 0.0, 0.1, 0.05, 0.1)};
  EXPECT_EQ(count(dgcs::render_tau(s), Tau::kObstacleMask), 32);
  s.obstacles.push_back(upright("b", xc + 0.1, yc, 0.0, 0.1, 0.05, 0.1));
  s.obstacles.push_back(upright("c", xc, yc + 0.05, 0.0, 0.1, 0.05, 0.1));
  EXPECT_EQ(count(dgcs::render_tau(s), Tau::kObstacleMask), 3 * 32);
  // Tiles of the whole table: every pixel once.
  Scene tiles = table_scene();
  for (int a = 0; a < 8; ++a)
    for (int b = 0; b < 16; ++b) tiles.obstacles.push_back(upright("t", -0.35 + 0.1 * a, -0.75 + 0.1 * b, 0.0, 0.1, 0.1, 0.01));
  EXPECT_EQ(count(dgcs::render_tau(tiles), Tau::kObstacleMask), 64 * 128);
}

TEST(TauRender, OrientationOfTheImage) {
  Scene s = table_scene();
  s.obstacles = {upright("left", 0.0, 0.5, 0.0, 0.05, 0.05, 0.1)};
  Bounds b = bounds(dgcs::render_tau(s), Tau::kObstacleMask);
  EXPECT_LT(b.c1, 64) << "+y appears in the left half";
  s.obstacles = {upright("top", 0.3, 0.0, 0.0, 0.05, 0.05, 0.1)};
  b = bounds(dgcs::render_tau(s), Tau::kObstacleMask);
  EXPECT_LT(b.r1, 16) << "+x appears near the top";
  s.obstacles = {upright("near robot", -0.3, -0.5, 0.0, 0.05, 0.05, 0.1)};
  b = bounds(dgcs::render_tau(s), Tau::kObstacleMask);
  EXPECT_GT(b.r0, 48) << "-x (the robot's side) at the bottom";
  EXPECT_GT(b.c0, 64) << "-y in the right half";
}

TEST(TauRender, DepthKeepsTheHighestSurface) {
  Scene s = table_scene();
  s.obstacles = {upright("tall", 0.0, 0.0, 0.0, 0.1, 0.1, 0.2), upright("low", 0.05, 0.05, 0.0, 0.1, 0.1, 0.05)};
  s.objects = {upright("object", -0.2, 0.3, 0.0, 0.05, 0.05, 0.08)};
  for (int order = 0; order < 2; ++order) {
    if (order) std::swap(s.obstacles[0], s.obstacles[1]);
    const Tau t = dgcs::render_tau(s);
    int i, j;
    ASSERT_TRUE(dgcs::world_to_pixel_index(TauCamera{}, 0.02, 0.02, &i, &j));  // both: the tall one wins
    EXPECT_FLOAT_EQ(t.at(Tau::kDepth, i, j), 0.8f);
    ASSERT_TRUE(dgcs::world_to_pixel_index(TauCamera{}, 0.08, 0.08, &i, &j));  // only the low one
    EXPECT_FLOAT_EQ(t.at(Tau::kDepth, i, j), 0.95f);
    ASSERT_TRUE(dgcs::world_to_pixel_index(TauCamera{}, -0.2, 0.3, &i, &j));  // the object is seen too
    EXPECT_FLOAT_EQ(t.at(Tau::kDepth, i, j), 0.92f);
    EXPECT_EQ(t.at(Tau::kObjectMask, i, j), 1.0f);
    EXPECT_EQ(t.at(Tau::kObstacleMask, i, j), 0.0f);
    EXPECT_EQ(count(t, Tau::kObjectMask), 16);
    EXPECT_EQ(count(t, Tau::kObstacleMask), 64 + 64 - 16);
  }
  // Another camera height moves every depth.
  TauCamera cam;
  cam.height = 1.5;
  const Tau t = dgcs::render_tau(s, cam);
  int i, j;
  ASSERT_TRUE(dgcs::world_to_pixel_index(cam, 0.02, 0.02, &i, &j));
  EXPECT_FLOAT_EQ(t.at(Tau::kDepth, i, j), 1.3f);
  EXPECT_FLOAT_EQ(t.at(Tau::kDepth, 0, 0), 1.5f);
}

TEST(TauRender, GoalRegionMask) {
  Scene s = table_scene();
  dgcs::GoalRegion g;
  g.pose.position = {0.1, -0.3, 0.0};
  g.size = {0.15, 0.1};  // 12 rows x 8 columns
  s.goals = {g};
  Tau t = dgcs::render_tau(s);
  EXPECT_EQ(count(t, Tau::kGoalMask), 96);
  Bounds b = bounds(t, Tau::kGoalMask);
  EXPECT_EQ(b.r1 - b.r0 + 1, 12);
  EXPECT_EQ(b.c1 - b.c0 + 1, 8);
  EXPECT_EQ(count(t, Tau::kObstacleMask), 0);
  for (int k = 0; k < 64 * 128; ++k) ASSERT_EQ(t.data[k], 1.0f) << "the goal region is flat: no depth";
  s.goals[0].pose.quat_wxyz = dgcs::quat_from_yaw(M_PI / 2);  // turned: 8 rows x 12 columns
  t = dgcs::render_tau(s);
  b = bounds(t, Tau::kGoalMask);
  EXPECT_EQ(count(t, Tau::kGoalMask), 96);
  EXPECT_EQ(b.r1 - b.r0 + 1, 8);
  EXPECT_EQ(b.c1 - b.c0 + 1, 12);
}

TEST(TauRender, OnlyTheFirstObjectAndGoalHaveMasks) {
  Scene s = table_scene();
  s.objects = {upright("first", 0.0, 0.0, 0.0, 0.05, 0.05, 0.05), upright("second", 0.2, 0.2, 0.0, 0.05, 0.05, 0.05)};
  const Tau t = dgcs::render_tau(s);
  EXPECT_EQ(count(t, Tau::kObjectMask), 16);
  int i, j;
  ASSERT_TRUE(dgcs::world_to_pixel_index(TauCamera{}, 0.2, 0.2, &i, &j));
  EXPECT_EQ(t.at(Tau::kObjectMask, i, j), 0.0f);
  EXPECT_FLOAT_EQ(t.at(Tau::kDepth, i, j), 0.95f);
}

TEST(TauRender, RotatedBoxesMatchTheExactFootprint) {
  Lcg rng{12345};
  const TauCamera cam;
  for (int trial = 0; trial < 300; ++trial) {
    const double sx = 0.03 + 0.1 * rng.next(), sy = 0.03 + 0.1 * rng.next();
    const double x = -0.3 + 0.6 * rng.next(), y = -0.7 + 1.4 * rng.next(), yaw = 2 * M_PI * rng.next();
    Scene s = table_scene();
    s.obstacles = {upright("r", x, y, yaw, sx, sy, 0.1)};
    const Tau t = dgcs::render_tau(s);
    const auto poly = dgcs::box_footprint_xy(s.obstacles[0]);
    ASSERT_EQ(poly.size(), 4u);
    int n = 0, wrong = 0;
    for (int i = 0; i < 64; ++i)
      for (int j = 0; j < 128; ++j) {
        const bool m = t.at(Tau::kObstacleMask, i, j) != 0.0f;
        n += m;
        wrong += m != centre_inside(poly, cam, i, j);
        ASSERT_FLOAT_EQ(t.at(Tau::kDepth, i, j), m ? 0.9f : 1.0f);
      }
    const double area_px = sx * sy / (kS * kS), perimeter_px = 2 * (sx + sy) / kS;
    // The mask's area: the footprint's within one row and one column worth of pixels.
    EXPECT_LE(std::fabs(n - area_px), (sx + sy) / kS) << "trial " << trial;
    // Against the exact rule (pixel centre inside): only a few pixels along the edges differ.
    EXPECT_LE(wrong, std::max(2.0, 0.2 * perimeter_px)) << "trial " << trial << ": " << wrong << " pixels";
  }
}

TEST(TauRender, TiltedBoxUsesItsProjectedHullAndHighestCorner) {
  // Lying on its side: turned 90 degrees about x, its y extent becomes its height.
  Scene s = table_scene();
  Box b;
  b.name = "lying";
  b.size = {0.1, 0.2, 0.05};  // after the turn: 0.1 (x) x 0.05 (y) footprint, 0.2 tall
  b.pose.position = {0.0, 0.0, 0.1};
  b.pose.quat_wxyz = dgcs::quat_axis_angle(dgcs::Vec3d{1, 0, 0}, M_PI / 2);
  s.obstacles = {b};
  EXPECT_NEAR(dgcs::box_top_z(b), 0.2, 1e-12);
  Tau t = dgcs::render_tau(s);
  EXPECT_EQ(count(t, Tau::kObstacleMask), 32);
  int i, j;
  ASSERT_TRUE(dgcs::world_to_pixel_index(TauCamera{}, 0.01, 0.01, &i, &j));
  EXPECT_FLOAT_EQ(t.at(Tau::kDepth, i, j), 0.8f);
  // Tilted 30 degrees about y: the footprint is the hull of the 8 projected corners (6 of
  // them), the top its highest corner.
  b.size = {0.1, 0.06, 0.12};
  b.pose.position = {0.0, 0.0, 0.1};
  b.pose.quat_wxyz = dgcs::quat_axis_angle(dgcs::Vec3d{0, 1, 0}, M_PI / 6);
  s.obstacles = {b};
  const auto hull = dgcs::box_footprint_xy(b);
  EXPECT_EQ(hull.size(), 4u);  // about y only: still a rectangle in xy
  const double ext_x = 0.1 * std::cos(M_PI / 6) + 0.12 * std::sin(M_PI / 6);
  const double top = 0.1 + 0.5 * (0.1 * std::sin(M_PI / 6) + 0.12 * std::cos(M_PI / 6));
  EXPECT_NEAR(dgcs::box_top_z(b), top, 1e-12);
  t = dgcs::render_tau(s);
  const double area_px = ext_x * 0.06 / (kS * kS);
  EXPECT_LE(std::fabs(count(t, Tau::kObstacleMask) - area_px), (ext_x + 0.06) / kS);
  ASSERT_TRUE(dgcs::world_to_pixel_index(TauCamera{}, 0.0, 0.0, &i, &j));
  EXPECT_FLOAT_EQ(t.at(Tau::kDepth, i, j), float(1.0 - top));
  // A general rotation: the hull has six corners.
  b.pose.quat_wxyz = dgcs::normalized(dgcs::Quatd{0.9, 0.3, 0.2, 0.1});
  EXPECT_EQ(dgcs::box_footprint_xy(b).size(), 6u);
}

TEST(TauRender, BoxesPartlyOrFarOutsideTheImage) {
  Scene s = table_scene();
  s.obstacles = {upright("edge", 0.4, 0.0, 0.0, 0.1, 0.05, 0.1), upright("far", 50.0, -1e6, 0.3, 0.1, 0.1, 0.1),
                 upright("huge", 0.0, 0.0, 0.2, 1e7, 1e7, 0.01)};
  const Tau t = dgcs::render_tau(s);
  EXPECT_EQ(count(t, Tau::kObstacleMask), 64 * 128);  // the huge one covers all
  s.obstacles.pop_back();
  const Tau u = dgcs::render_tau(s);
  EXPECT_EQ(count(u, Tau::kObstacleMask), 16);  // half of the edge box: 4 rows x 4 columns
  s.obstacles = {upright("sunk", 0.0, 0.0, 0.0, 0.1, 0.1, 0.1)};
  s.obstacles[0].pose.position.z = -0.2;  // below the table top: a mask, but no height
  const Tau v = dgcs::render_tau(s);
  EXPECT_EQ(count(v, Tau::kObstacleMask), 64);
  for (int k = 0; k < 64 * 128; ++k) ASSERT_EQ(v.data[k], 1.0f);
}

TEST(TauRender, ThinBoxesDoNotVanish) {
  Scene s = table_scene();
  s.obstacles = {upright("thin", 0.0, 0.0 - 0.5 * kS, 0.0, 0.2, 0.004, 0.1)};  // 4 mm over a column of centres
  EXPECT_EQ(count(dgcs::render_tau(s), Tau::kObstacleMask), 16);
}

TEST(TauRender, BatchEqualsOneByOne) {
  std::vector<Scene> scenes;
  Lcg rng{7};
  for (int k = 0; k < 5; ++k) {
    Scene s = table_scene();
    for (int o = 0; o < 4; ++o)
      s.obstacles.push_back(upright("o", -0.3 + 0.6 * rng.next(), -0.7 + 1.4 * rng.next(), 6.3 * rng.next(), 0.04 + 0.08 * rng.next(),
                                    0.04 + 0.08 * rng.next(), 0.05 + 0.2 * rng.next()));
    s.objects = {upright("obj", -0.3 + 0.6 * rng.next(), -0.7 + 1.4 * rng.next(), 6.3 * rng.next(), 0.05, 0.04, 0.1)};
    dgcs::GoalRegion g;
    g.pose.position = {0.1, 0.2 * k - 0.4, 0};
    g.size = {0.12, 0.18};
    s.goals = {g};
    scenes.push_back(s);
  }
  std::vector<float> out(scenes.size() * Tau::kSize, -1.0f);
  dgcs::render_tau_batch(scenes, out.data());
  for (size_t k = 0; k < scenes.size(); ++k) {
    const Tau t = dgcs::render_tau(scenes[k]);
    EXPECT_TRUE(std::equal(t.data.begin(), t.data.end(), out.begin() + long(k * Tau::kSize))) << "scene " << k;
    EXPECT_GT(count(t, Tau::kObstacleMask), 0);
    EXPECT_GT(count(t, Tau::kObjectMask), 0);
    EXPECT_GT(count(t, Tau::kGoalMask), 0);
  }
  dgcs::render_tau_batch({}, nullptr);
}

TEST(TauRender, RefusesNonFiniteGeometryNamingTheBox) {
  Scene s = table_scene();
  s.obstacles = {upright("ok", 0, 0, 0, 0.1, 0.1, 0.1), upright("bad", 0, 0, 0, 0.1, 0.1, 0.1)};
  s.obstacles[1].pose.position.y = NAN;
  try {
    dgcs::render_tau(s);
    FAIL() << "no error";
  } catch (const dgcs::Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("obstacles[1]"), std::string::npos) << m;
    EXPECT_NE(m.find("bad"), std::string::npos) << m;
  }
  s.obstacles.pop_back();
  s.objects = {upright("obj", 0, 0, 0, 0.1, 0.1, 0.1)};
  s.objects[0].pose.quat_wxyz = {0, 0, 0, 0};
  EXPECT_THROW(dgcs::render_tau(s), dgcs::Error);
  s.objects.clear();
  TauCamera cam;
  cam.pixel_size = 0;
  EXPECT_THROW(dgcs::render_tau(s, cam), dgcs::Error);
  cam = TauCamera{};
  cam.height = INFINITY;
  EXPECT_THROW(dgcs::render_tau(s, cam), dgcs::Error);
  std::vector<Scene> batch = {table_scene(), s};
  batch[1].obstacles = {upright("nan", 0, 0, 0, NAN, 0.1, 0.1)};
  try {
    std::vector<float> out(2 * Tau::kSize);
    dgcs::render_tau_batch(batch, out.data());
    FAIL() << "no error";
  } catch (const dgcs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("scene 1"), std::string::npos) << e.what();
  }
}

TEST(TauRender, SavesAsNpyOfShape4x64x128) {
  Scene s = table_scene();
  s.obstacles = {upright("o", 0.1, 0.1, 0.3, 0.08, 0.06, 0.2)};
  const Tau t = dgcs::render_tau(s);
  const dgcs::NpyArray a = dgcs::decode_npy(dgcs::encode_npy({4, 64, 128}, t.data.data()));
  EXPECT_EQ(a.shape, (std::vector<std::size_t>{4, 64, 128}));
  EXPECT_EQ(a.values<float>(), t.data);
}

// ---- the picture ----

Scene demo_scene() {
  Scene s = table_scene();
  s.seed = 7;
  s.obstacles = {upright("o1", 0.15, 0.35, 0.4, 0.10, 0.06, 0.22), upright("o2", -0.05, -0.30, 1.1, 0.05, 0.12, 0.08),
                 upright("o3", 0.25, -0.10, 0.0, 0.12, 0.12, 0.15)};
  s.objects = {upright("object", 0.0, 0.15, 0.3, 0.05, 0.04, 0.10)};
  dgcs::GoalRegion g;
  g.pose.position = {0.2, -0.45, 0};
  g.pose.quat_wxyz = dgcs::quat_from_yaw(0.25);
  g.size = {0.16, 0.12};
  s.goals = {g};
  return s;
}

struct Px {
  int r, g, b;
};
Px pixel_at(const dgcs::ScenePicture& p, const std::vector<std::uint8_t>& rgb, const dgcs::Vec3d& w) {
  const auto c = p.top_view_pixel(w);
  const int col = int(std::lround(c[0])), row = int(std::lround(c[1]));
  const size_t k = (size_t(row) * p.width() + col) * 3;
  return {rgb[k], rgb[k + 1], rgb[k + 2]};
}

TEST(ScenePicture, SizeAndLayout) {
  const dgcs::ScenePicture p(demo_scene());
  const auto r = p.top_view_rect();
  EXPECT_EQ(r[2], 640) << "1.6 m at 4 px/cm";
  EXPECT_GE(r[3], 320) << "0.8 m at 4 px/cm, and room for the robot's base";
  EXPECT_LE(r[3], 360);
  EXPECT_GE(p.width(), 4 * 2 * 128) << "four tau channels at 2x side by side";
  EXPECT_GT(p.height(), r[1] + r[3] + 2 * 64);
  EXPECT_EQ(p.rgb().size(), size_t(p.width()) * p.height() * 3);
  // The top view's orientation: +x up, +y left.
  const auto o = p.top_view_pixel({0, 0, 0}), x = p.top_view_pixel({0.1, 0, 0}), y = p.top_view_pixel({0, 0.1, 0});
  EXPECT_NEAR(x[1] - o[1], -40, 1e-9);
  EXPECT_NEAR(x[0], o[0], 1e-9);
  EXPECT_NEAR(y[0] - o[0], -40, 1e-9);
  EXPECT_NEAR(o[0], r[0] + 320 - 0.5, 1e-9);
}

TEST(ScenePicture, ThingsHaveTheirColours) {
  const Scene s = demo_scene();
  const dgcs::ScenePicture p(s);
  const auto rgb = p.rgb();
  for (const Box& b : s.obstacles) {
    const Px c = pixel_at(p, rgb, b.pose.position);
    EXPECT_GT(c.r, c.g + 60) << b.name << " is reddish: " << c.r << " " << c.g << " " << c.b;
    EXPECT_GT(c.r, c.b + 60) << b.name;
  }
  // Taller obstacles are darker.
  const Px tall = pixel_at(p, rgb, s.obstacles[0].pose.position), low = pixel_at(p, rgb, s.obstacles[1].pose.position);
  EXPECT_LT(tall.r + tall.g + tall.b, low.r + low.g + low.b);
  const Px obj = pixel_at(p, rgb, s.objects[0].pose.position);
  EXPECT_GT(obj.b, obj.r + 80) << "the object is blue";
  const Px goal = pixel_at(p, rgb, s.goals[0].pose.position);
  EXPECT_GT(goal.g, goal.r + 15) << "the goal region is tinted green";
  EXPECT_GT(goal.g, goal.b + 15);
  EXPECT_GT(goal.r, 100) << "and translucent over the table";
  const Px table = pixel_at(p, rgb, {0.3, 0.7, 0});
  EXPECT_NEAR(table.r, table.g, 8) << "the table is grey";
  EXPECT_NEAR(table.g, table.b, 8);
  const Px base = pixel_at(p, rgb, {-0.35, 0.03, 0});
  EXPECT_LT(base.r + base.g + base.b, 3 * 90) << "the robot's base is dark";
}

TEST(ScenePicture, DrawingOverTheTopView) {
  dgcs::ScenePicture p(demo_scene());
  const dgcs::Vec3d at{-0.1, -0.5, 0.3};
  p.draw_sphere_top(at, 0.03, {255, 0, 255}, 1.0);
  Px c = pixel_at(p, p.rgb(), at);
  EXPECT_EQ(c.r, 255);
  EXPECT_EQ(c.g, 0);
  EXPECT_EQ(c.b, 255);
  const dgcs::Vec3d at2{-0.1, 0.5, 0.3};
  const Px before = pixel_at(p, p.rgb(), at2);
  p.draw_sphere_top(at2, 0.03, {0, 0, 0}, 0.5);
  c = pixel_at(p, p.rgb(), at2);
  EXPECT_NEAR(c.r, before.r / 2.0, 1.5) << "half transparent";
  p.draw_box_top(upright("held", 0.3, 0.6, 0.5, 0.05, 0.05, 0.05), {0, 200, 0});
  c = pixel_at(p, p.rgb(), {0.3, 0.6, 0});
  EXPECT_EQ(c.g, 200);
  p.draw_segment_top({0.0, -0.2, 0}, {0.0, -0.6, 0}, {0, 0, 255}, 0.01);
  c = pixel_at(p, p.rgb(), {0.0, -0.4, 0});
  EXPECT_EQ(c.b, 255);
  p.draw_text_top({0.3, 0.0, 0}, "q1", {0, 0, 0});
  p.add_note("a note");
  EXPECT_THROW(p.draw_sphere_top({NAN, 0, 0}, 0.1, {0, 0, 0}), dgcs::Error);
}

TEST(ScenePicture, SavesAValidPngAtomically) {
  const fs::path dir = temp_dir("picture");
  const dgcs::ScenePicture p(demo_scene());
  const std::string path = (dir / "scene.png").string();
  p.save_png(path);
  const dgcs::PngImage img = dgcs::decode_png(dgcs::read_file(path));
  EXPECT_EQ(img.width, p.width());
  EXPECT_EQ(img.height, p.height());
  EXPECT_EQ(img.channels, 3);
  EXPECT_EQ(img.pixels, p.rgb());
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1) << "no temporary file left";
  EXPECT_THROW(p.save_png((dir / "missing" / "x.png").string()), dgcs::Error);
  fs::remove_all(dir);
}

TEST(ScenePicture, HandlesSparseScenesAndOptions) {
  Scene s;  // no table size, no robot, nothing: the view is tau's field
  const dgcs::ScenePicture p(s);
  EXPECT_EQ(p.top_view_rect()[2], 640);
  EXPECT_EQ(p.top_view_rect()[3], 320);
  dgcs::ScenePictureOptions o;
  o.px_per_m = 200;
  o.tau_zoom = 1;
  o.title = "custom";
  const dgcs::ScenePicture q(demo_scene(), o);
  EXPECT_EQ(q.top_view_rect()[2], 320);
  o.tau_zoom = 0;
  EXPECT_THROW(dgcs::ScenePicture(demo_scene(), o), dgcs::Error);
}

// ---- `dgcs render` ----

TEST(TauCli, RenderWritesThePictureAndTau) {
  const fs::path dir = temp_dir("render_cli");
  const Scene s = demo_scene();
  const std::string scene = (dir / "s.json").string(), png = (dir / "s.png").string(), npy = (dir / "t.npy").string();
  dgcs::save_scene(scene, s);
  const std::string cmd = std::string(DGCS_CLI) + " render " + scene + " --out " + png + " --tau-out " + npy + " > " +
                          (dir / "out.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << dgcs::read_file((dir / "out.txt").string());
  const dgcs::PngImage img = dgcs::decode_png(dgcs::read_file(png));
  const dgcs::ScenePicture p(dgcs::load_scene(scene));
  EXPECT_EQ(img.width, p.width());
  EXPECT_EQ(img.pixels, p.rgb());
  const dgcs::NpyArray a = dgcs::load_npy(npy);
  EXPECT_EQ(a.shape, (std::vector<std::size_t>{4, 64, 128}));
  EXPECT_EQ(a.values<float>(), dgcs::render_tau(dgcs::load_scene(scene)).data);
  // Usage errors exit 2, a missing scene file 1.
  EXPECT_EQ(WEXITSTATUS(std::system((std::string(DGCS_CLI) + " render " + scene + " > /dev/null 2>&1").c_str())), 2);
  EXPECT_EQ(WEXITSTATUS(std::system((std::string(DGCS_CLI) + " render " + scene + " --out " + png + " --bogus 1 > /dev/null 2>&1").c_str())), 2);
  EXPECT_EQ(WEXITSTATUS(std::system((std::string(DGCS_CLI) + " render " + (dir / "none.json").string() + " --out " + png + " > /dev/null 2>&1").c_str())), 1);
  fs::remove_all(dir);
}

}  // namespace
