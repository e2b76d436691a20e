#include "dgcs/scenes/tau.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

#include "dgcs/error.h"

namespace dgcs {
namespace {

using Pt = std::array<double, 2>;

double cross2(const Pt& o, const Pt& a, const Pt& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

// Convex hull (Andrew's monotone chain), counter-clockwise, without collinear or repeated points.
std::vector<Pt> convex_hull(std::vector<Pt> p) {
  std::sort(p.begin(), p.end());
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<Pt> h(2 * p.size());
  size_t k = 0;
  const double eps = 1e-12;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross2(h[k - 2], h[k - 1], p[i]) <= eps) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross2(h[k - 2], h[k - 1], p[i]) <= eps) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  return h;
}

std::string box_label(const Box& box) { return "box '" + box.name + "'"; }

Mat3d checked_rotation(const Quatd& q, const std::string& what) {
  const double n2 = norm2(q);
  if (!std::isfinite(n2) || n2 < 1e-12) throw Error(what + ": quat_wxyz must be a finite, non-zero quaternion");
  return to_matrix(normalized(q));
}

void check_finite(const Vec3d& v, const std::string& what) {
  if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) throw Error(what + " is not finite");
}

std::array<Vec3d, 8> box_corners(const Box& box) {
  const std::string what = box_label(box);
  check_finite(box.pose.position, what + ": position");
  check_finite(box.size, what + ": size");
  const Mat3d R = checked_rotation(box.pose.quat_wxyz, what);
  std::array<Vec3d, 8> c;
  for (int k = 0; k < 8; ++k) {
    const Vec3d local{(k & 1 ? 0.5 : -0.5) * box.size.x, (k & 2 ? 0.5 : -0.5) * box.size.y,
                      (k & 4 ? 0.5 : -0.5) * box.size.z};
    c[k] = R * local + box.pose.position;
  }
  return c;
}

// Sutherland-Hodgman: the part of convex polygon `poly` where n . p >= c.
std::vector<Pt> clip_half_plane(const std::vector<Pt>& poly, const Pt& n, double c) {
  std::vector<Pt> out;
  const size_t m = poly.size();
  for (size_t k = 0; k < m; ++k) {
    const Pt& a = poly[k];
    const Pt& b = poly[(k + 1) % m];
    const double da = n[0] * a[0] + n[1] * a[1] - c, db = n[0] * b[0] + n[1] * b[1] - c;
    if (da >= 0) out.push_back(a);
    if ((da >= 0) != (db >= 0)) {
      const double t = da / (da - db);
      out.push_back({a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])});
    }
  }
  return out;
}

// The polygon moved inwards: each edge by `scale` * 0.5 max(|n_x|, |n_y|) pixels along its
// unit normal n. cv::fillConvexPoly fills every pixel its (rounded) outline and scanline
// spans touch, which is the exact polygon grown by about that much; drawing the inset one
// fills the pixels whose centres lie inside the exact polygon (exactly so for axis-aligned
// edges, within the outline's rounding for slanted ones).
std::vector<Pt> inset_for_opencv(const std::vector<Pt>& poly, double scale) {
  double area2 = 0;
  for (size_t k = 0; k < poly.size(); ++k) {
    const Pt& a = poly[k];
    const Pt& b = poly[(k + 1) % poly.size()];
    area2 += a[0] * b[1] - a[1] * b[0];
  }
  const double sign = area2 >= 0 ? 1.0 : -1.0;  // the interior is left of the edges when > 0
  std::vector<Pt> out = poly;
  for (size_t k = 0; k < poly.size() && !out.empty(); ++k) {
    const Pt& a = poly[k];
    const Pt& b = poly[(k + 1) % poly.size()];
    const double dx = b[0] - a[0], dy = b[1] - a[1], len = std::hypot(dx, dy);
    if (len < 1e-12) continue;
    const Pt n{-sign * dy / len, sign * dx / len};  // inward unit normal
    const double d = scale * 0.5 * std::max(std::fabs(n[0]), std::fabs(n[1]));
    out = clip_half_plane(out, n, n[0] * a[0] + n[1] * a[1] + d);
  }
  return out;
}

constexpr int kShift = 8;  // sub-pixel bits of the points given to OpenCV
// cv::fillConvexPoly snaps each vertex to the nearest row before it interpolates the edges, so
// a slanted edge may be off by up to half a pixel times its slope. Drawing at kSuper times the
// resolution and reading the fine pixel at each tau pixel's centre leaves 1/(2 kSuper) of that.
constexpr int kSuper = 5;

// Sets img(i, j) = value wherever the pixel centre of tau pixel (i, j) lies inside `poly_W`
// (world xy, convex). Edges exactly through a pixel centre: half-open (see below), so that
// boxes which tile the table cover each pixel once.
void fill_footprint(cv::Mat& img, const std::vector<Pt>& poly_W, const TauCamera& cam, float value) {
  if (poly_W.empty()) return;
  std::vector<Pt> poly;  // tau pixel coordinates, {col, row} (OpenCV's x, y)
  poly.reserve(poly_W.size());
  double lo_x = 1e300, hi_x = -1e300, lo_y = 1e300, hi_y = -1e300;
  for (const Pt& p : poly_W) {
    const PixelCoord q = world_to_pixel(cam, p[0], p[1]);
    poly.push_back({q.col, q.row});
    lo_x = std::min(lo_x, q.col); hi_x = std::max(hi_x, q.col);
    lo_y = std::min(lo_y, q.row); hi_y = std::max(hi_y, q.row);
  }
  // The tau pixels whose centres can be inside, and one more on each side: which of those on
  // the border are in is the fine raster's to say (a coordinate may be off by rounding).
  const int c0 = std::max(0, int(std::floor(std::max(lo_x, -2.0)))), c1 = std::min(img.cols - 1, int(std::ceil(std::min(hi_x, img.cols + 1.0))));
  const int r0 = std::max(0, int(std::floor(std::max(lo_y, -2.0)))), r1 = std::min(img.rows - 1, int(std::ceil(std::min(hi_y, img.rows + 1.0))));
  if (c0 > c1 || r0 > r1) return;
  // Fine coordinates of the window: tau pixel centre (i, j) is fine pixel centre
  // (kSuper (i - r0) + kSuper / 2, kSuper (j - c0) + kSuper / 2).
  std::vector<Pt> fine;
  fine.reserve(poly.size());
  for (const Pt& p : poly) fine.push_back({kSuper * (p[0] - c0 + 0.5) - 0.5, kSuper * (p[1] - r0 + 0.5) - 0.5});
  const int fw = kSuper * (c1 - c0 + 1), fh = kSuper * (r1 - r0 + 1);
  // Clip to a frame around the window: keeps the fixed-point numbers small (the polygon is convex).
  fine = clip_half_plane(fine, {1, 0}, -4.0);
  fine = clip_half_plane(fine, {0, 1}, -4.0);
  fine = clip_half_plane(fine, {-1, 0}, -(fw + 4.0));
  fine = clip_half_plane(fine, {0, -1}, -(fh + 4.0));
  if (fine.empty()) return;
  // A footprint thinner than a fine pixel would vanish when inset fully: inset it less.
  std::vector<Pt> inset;
  for (double scale : {1.0, 0.5, 0.25, 0.0}) {
    inset = inset_for_opencv(fine, scale);
    if (!inset.empty()) break;
  }
  if (inset.empty()) inset = fine;
  std::vector<cv::Point> pts;
  pts.reserve(inset.size());
  const double one = double(1 << kShift);
  for (const Pt& p : inset) {
    // Round to the fixed-point grid, then one step up-left: pixel centres exactly on the
    // shape's top or left edge (+x, +y side) are then in it, those exactly on its bottom or
    // right edge are not (half-open: shapes that share an edge never share a pixel).
    pts.emplace_back(int(std::lround(p[0] * one)) - 1, int(std::lround(p[1] * one)) - 1);
  }
  cv::Mat m = cv::Mat::zeros(fh, fw, CV_8UC1);
  cv::fillConvexPoly(m, pts.data(), int(pts.size()), cv::Scalar(1), cv::LINE_8, kShift);
  for (int i = r0; i <= r1; ++i) {
    const std::uint8_t* row = m.ptr<std::uint8_t>(kSuper * (i - r0) + kSuper / 2);
    float* out = img.ptr<float>(i);
    for (int j = c0; j <= c1; ++j)
      if (row[kSuper * (j - c0) + kSuper / 2]) out[j] = value;
  }
}

}  // namespace

void TauCamera::validate() const {
  DGCS_CHECK(std::isfinite(height) && height > 0, "TauCamera: height must be finite and > 0, got " + std::to_string(height));
  DGCS_CHECK(std::isfinite(pixel_size) && pixel_size > 0,
             "TauCamera: pixel_size must be finite and > 0, got " + std::to_string(pixel_size));
  DGCS_CHECK(std::isfinite(x_top) && std::isfinite(y_left), "TauCamera: x_top and y_left must be finite");
}

PixelCoord world_to_pixel(const TauCamera& cam, double x_W, double y_W) {
  return {(cam.x_top - x_W) / cam.pixel_size - 0.5, (cam.y_left - y_W) / cam.pixel_size - 0.5};
}

std::array<double, 2> pixel_to_world(const TauCamera& cam, double row, double col) {
  return {cam.x_top - (row + 0.5) * cam.pixel_size, cam.y_left - (col + 0.5) * cam.pixel_size};
}

bool world_to_pixel_index(const TauCamera& cam, double x_W, double y_W, int* row, int* col) {
  const PixelCoord p = world_to_pixel(cam, x_W, y_W);
  const double r = std::floor(p.row + 0.5), c = std::floor(p.col + 0.5);
  if (!(r >= 0 && r < Tau::kHeight && c >= 0 && c < Tau::kWidth)) return false;
  *row = int(r);
  *col = int(c);
  return true;
}

std::vector<std::array<double, 2>> box_footprint_xy(const Box& box) {
  const auto c = box_corners(box);
  std::vector<Pt> p;
  p.reserve(8);
  for (const Vec3d& v : c) p.push_back({v.x, v.y});
  return convex_hull(std::move(p));
}

double box_top_z(const Box& box) {
  const auto c = box_corners(box);
  double top = c[0].z;
  for (const Vec3d& v : c) top = std::max(top, v.z);
  return top;
}

std::vector<std::array<double, 2>> goal_footprint_xy(const GoalRegion& goal) {
  const std::string what = "goal region";
  check_finite(goal.pose.position, what + ": position");
  if (!std::isfinite(goal.size[0]) || !std::isfinite(goal.size[1])) throw Error(what + ": size is not finite");
  const Mat3d R = checked_rotation(goal.pose.quat_wxyz, what);
  std::vector<Pt> p;
  for (int k = 0; k < 4; ++k) {
    const Vec3d local{(k & 1 ? 0.5 : -0.5) * goal.size[0], (k & 2 ? 0.5 : -0.5) * goal.size[1], 0.0};
    const Vec3d w = R * local + goal.pose.position;
    p.push_back({w.x, w.y});
  }
  return convex_hull(std::move(p));
}

void render_tau_into(const Scene& scene, float* out, const TauCamera& cam) {
  DGCS_CHECK(out != nullptr, "render_tau_into: out is null");
  cam.validate();
  constexpr int H = Tau::kHeight, W = Tau::kWidth;
  auto channel = [&](int c) { return cv::Mat(H, W, CV_32FC1, out + std::size_t(c) * H * W); };
  cv::Mat depth = channel(Tau::kDepth), object = channel(Tau::kObjectMask), goal = channel(Tau::kGoalMask),
          obstacles = channel(Tau::kObstacleMask);
  object.setTo(0.0f);
  goal.setTo(0.0f);
  obstacles.setTo(0.0f);

  // Heights above the table, drawn lowest first so that each pixel keeps its highest surface.
  struct Top {
    double z;
    std::vector<Pt> footprint;
  };
  std::vector<Top> tops;
  auto add = [&](const Box& b, const std::string& where) {
    try {
      Top t{box_top_z(b), box_footprint_xy(b)};
      if (t.z > 0) tops.push_back(std::move(t));
    } catch (const Error& e) {
      throw Error("render_tau: " + where + ": " + e.what());
    }
  };
  for (size_t k = 0; k < scene.obstacles.size(); ++k) add(scene.obstacles[k], "obstacles[" + std::to_string(k) + "]");
  for (size_t k = 0; k < scene.objects.size(); ++k) add(scene.objects[k], "objects[" + std::to_string(k) + "]");
  std::stable_sort(tops.begin(), tops.end(), [](const Top& a, const Top& b) { return a.z < b.z; });
  depth.setTo(0.0f);  // holds heights until the end
  for (const Top& t : tops) fill_footprint(depth, t.footprint, cam, float(t.z));
  float* d = depth.ptr<float>();
  for (int k = 0; k < H * W; ++k) d[k] = float(cam.height - double(d[k]));  // depth = camera height - height

  for (const Box& b : scene.obstacles) fill_footprint(obstacles, box_footprint_xy(b), cam, 1.0f);
  if (!scene.objects.empty()) fill_footprint(object, box_footprint_xy(scene.objects[0]), cam, 1.0f);
  // Assembly has no goal region: its goal channel shows the second object (the one robot_b
  // assembles), so the network can tell the two objects apart (docs/tau.md).
  if (scene.task == "assembly" && scene.objects.size() > 1)
    fill_footprint(goal, box_footprint_xy(scene.objects[1]), cam, 1.0f);
  if (!scene.goals.empty()) {
    try {
      fill_footprint(goal, goal_footprint_xy(scene.goals[0]), cam, 1.0f);
    } catch (const Error& e) {
      throw Error(std::string("render_tau: goals[0]: ") + e.what());
    }
  }
}

Tau render_tau(const Scene& scene, const TauCamera& cam) {
  Tau tau;
  render_tau_into(scene, tau.data.data(), cam);
  return tau;
}

void render_tau_batch(const std::vector<Scene>& scenes, float* out, const TauCamera& cam) {
  DGCS_CHECK(out != nullptr || scenes.empty(), "render_tau_batch: out is null");
  for (size_t b = 0; b < scenes.size(); ++b) {
    try {
      render_tau_into(scenes[b], out + b * Tau::kSize, cam);
    } catch (const Error& e) {
      throw Error("scene " + std::to_string(b) + " of the batch: " + e.what());
    }
  }
}

}  // namespace dgcs
