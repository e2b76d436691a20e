#include "dgcs/scenes/scene_picture.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dgcs/error.h"
#include "dgcs/io/png.h"

namespace dgcs {
namespace {

using Pt = std::array<double, 2>;

constexpr int kShift = 4;  // sub-pixel bits of what is drawn on the top view
constexpr double kOne = 1 << kShift;
constexpr int kMargin = 16;
constexpr int kTitleH = 40;
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kBaseRadius = 0.07;  // the robot base's disc in the top view, m

const cv::Scalar kInk(40, 40, 40), kFaint(110, 110, 110), kPaper(252, 252, 250);
const cv::Scalar kTable(206, 206, 202), kTableGrid(190, 190, 186), kTableEdge(120, 120, 118);
const cv::Scalar kObject(40, 100, 230), kGoal(20, 150, 60), kRobot(45, 45, 50);

cv::Scalar scalar(Rgb c) { return cv::Scalar(c.r, c.g, c.b); }
cv::Scalar darker(const cv::Scalar& c, double f = 0.55) { return cv::Scalar(c[0] * f, c[1] * f, c[2] * f); }
cv::Scalar mix(const cv::Scalar& a, const cv::Scalar& b, double t) {
  return cv::Scalar(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t);
}

// Obstacles: light red when low, dark red when tall (t = height / the scene's tallest).
cv::Scalar obstacle_color(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return mix(cv::Scalar(245, 160, 150), cv::Scalar(140, 15, 20), t);
}

// A viridis-like colour map: linear between nine samples of matplotlib's viridis.
cv::Vec3b viridis(double t) {
  static const unsigned char k[9][3] = {{68, 1, 84},    {71, 45, 123},  {59, 82, 139},  {44, 114, 142}, {33, 145, 140},
                                        {40, 174, 128}, {94, 201, 98}, {173, 220, 48}, {253, 231, 37}};
  if (!(t >= 0)) t = 0;  // NaN too
  if (t > 1) t = 1;
  const double s = t * 8;
  const int i = std::min(int(s), 7);
  const double f = s - i;
  cv::Vec3b out;
  for (int c = 0; c < 3; ++c) out[c] = cv::saturate_cast<uchar>(k[i][c] + (k[i + 1][c] - k[i][c]) * f);
  return out;
}

cv::Point fixed(double col, double row) { return cv::Point(int(std::lround(col * kOne)), int(std::lround(row * kOne))); }

void text(cv::Mat& img, const std::string& s, cv::Point org, double scale, const cv::Scalar& color, int thick = 1) {
  cv::putText(img, s, org, kFont, scale, color, thick, cv::LINE_AA);
}
int text_width(const std::string& s, double scale, int thick = 1) {
  int base = 0;
  return cv::getTextSize(s, kFont, scale, thick, &base).width;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// What the top view writes beside an obstacle: its name when short, else "o<index>".
std::string short_label(const Box& b, size_t index) {
  if (!b.name.empty() && b.name.size() <= 4) return b.name;
  return "o" + std::to_string(index);
}

}  // namespace

struct ScenePicture::Impl {
  cv::Mat canvas;         // RGB
  cv::Rect top_rect;      // the top view inside canvas
  double ppm = 400;       // top-view pixels per metre
  double x_top = 0.4, y_left = 0.8;  // world x of the top view's top edge, y of its left edge
  cv::Point note_at;      // where add_note writes its next line
  int note_right = 0;

  cv::Mat top() { return canvas(top_rect); }
  Pt px(double x, double y) const { return {(y_left - y) * ppm - 0.5, (x_top - x) * ppm - 0.5}; }  // {col, row}
  cv::Point fx(double x, double y) const {
    const Pt p = px(x, y);
    return fixed(p[0], p[1]);
  }

  // Draws with `draw` on the top view at opacity alpha (only where `draw` paints).
  template <class F>
  void blended(double alpha, F draw) {
    cv::Mat t = top();
    if (alpha >= 1.0) { draw(t); return; }
    if (alpha <= 0.0) return;
    cv::Mat over = t.clone();
    draw(over);
    cv::addWeighted(over, alpha, t, 1.0 - alpha, 0.0, t);
  }

  void outline(const std::vector<Pt>& poly_W, const cv::Scalar& color, int px) {
    std::vector<cv::Point> pts;
    for (const Pt& p : poly_W) pts.push_back(fx(p[0], p[1]));
    if (pts.empty()) return;
    cv::Mat t = top();
    cv::polylines(t, std::vector<std::vector<cv::Point>>{pts}, true, color, px, cv::LINE_AA, kShift);
  }

  void polygon(const std::vector<Pt>& poly_W, const cv::Scalar& fill, const cv::Scalar& edge, double alpha, int edge_px = 1) {
    std::vector<cv::Point> pts;
    for (const Pt& p : poly_W) pts.push_back(fx(p[0], p[1]));
    if (pts.empty()) return;
    blended(alpha, [&](cv::Mat& m) {
      cv::fillConvexPoly(m, pts.data(), int(pts.size()), fill, cv::LINE_AA, kShift);
      if (edge_px > 0) cv::polylines(m, std::vector<std::vector<cv::Point>>{pts}, true, edge, edge_px, cv::LINE_AA, kShift);
    });
  }
};

ScenePicture::ScenePicture(const Scene& scene, const ScenePictureOptions& opt) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  DGCS_CHECK(std::isfinite(opt.px_per_m) && opt.px_per_m >= 20 && opt.px_per_m <= 2000,
             "ScenePicture: px_per_m must be in [20, 2000], got " + std::to_string(opt.px_per_m));
  DGCS_CHECK(opt.tau_zoom >= 1 && opt.tau_zoom <= 8, "ScenePicture: tau_zoom must be in [1, 8], got " + std::to_string(opt.tau_zoom));
  const Tau tau = render_tau(scene, opt.camera);  // validates the camera and the boxes

  // The view: the table's footprint, or tau's field where the table has no size.
  const TauCamera& cam = opt.camera;
  double x_lo = cam.x_top - Tau::kHeight * cam.pixel_size, x_hi = cam.x_top;
  double y_lo = cam.y_left - Tau::kWidth * cam.pixel_size, y_hi = cam.y_left;
  if (scene.table.size.x > 0 && scene.table.size.y > 0) {
    const auto fp = box_footprint_xy(scene.table);
    x_lo = y_lo = 1e300;
    x_hi = y_hi = -1e300;
    for (const Pt& p : fp) {
      x_lo = std::min(x_lo, p[0]); x_hi = std::max(x_hi, p[0]);
      y_lo = std::min(y_lo, p[1]); y_hi = std::max(y_hi, p[1]);
    }
  }
  const double tx_lo = x_lo, tx_hi = x_hi, ty_lo = y_lo, ty_hi = y_hi;  // the table's part
  // ... grown to show the robots' bases (a disc of kBaseRadius) where they stand off the table.
  for (const RobotPlacement& r : scene.robots) {
    const Vec3d p = r.base.position;
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
    // a mobile base moves: show 0.6 m around its nominal pose (where solutions put it)
    const double m = r.mobile ? 0.6 : kBaseRadius + 0.02;
    x_lo = std::min(x_lo, std::max(p.x - m, x_lo - 1.0)); x_hi = std::max(x_hi, std::min(p.x + m, x_hi + 1.0));
    y_lo = std::min(y_lo, std::max(p.y - m, y_lo - 1.0)); y_hi = std::max(y_hi, std::min(p.y + m, y_hi + 1.0));
  }
  d.ppm = opt.px_per_m;
  // Keep the top view below 2400 x 1600 pixels whatever the table.
  d.ppm = std::min({d.ppm, 2400.0 / (y_hi - y_lo), 1600.0 / (x_hi - x_lo)});
  d.x_top = x_hi;
  d.y_left = y_hi;
  const int top_w = std::max(1, int(std::lround((y_hi - y_lo) * d.ppm)));
  const int top_h = std::max(1, int(std::lround((x_hi - x_lo) * d.ppm)));

  // Layout: title; top view | legend; scale bar; tau heading; four channels with captions.
  const int z = opt.tau_zoom, pw = Tau::kWidth * z, ph = Tau::kHeight * z, gap = 12;
  const int legend_w = 300;
  const int width = std::max(kMargin + top_w + 20 + legend_w + kMargin, kMargin + 4 * pw + 3 * gap + kMargin);
  const int top_y = kTitleH;
  const int scale_y = top_y + top_h + 8;
  const int tau_head_y = scale_y + 34;
  const int panel_y = tau_head_y + 12;
  const int height = panel_y + ph + 40 + kMargin;
  d.canvas = cv::Mat(height, width, CV_8UC3, kPaper);
  d.top_rect = cv::Rect(kMargin, top_y, top_w, top_h);
  cv::Mat& C = d.canvas;

  // Title.
  std::string title = opt.title;
  if (title.empty()) {
    title = (scene.task.empty() ? std::string("scene") : scene.task) + "   seed " + std::to_string(scene.seed);
  }
  text(C, title, {kMargin, 27}, 0.75, kInk, 2);
  const std::string counts = std::to_string(scene.obstacles.size()) + " obstacles, " +
                             std::to_string(scene.objects.size()) + " object" + (scene.objects.size() == 1 ? "" : "s") +
                             ", " + std::to_string(scene.goals.size()) + " goal region" + (scene.goals.size() == 1 ? "" : "s");
  text(C, counts, {kMargin + text_width(title, 0.75, 2) + 24, 27}, 0.5, kFaint);

  // Top view: the table with a 10 cm grid.
  cv::Mat T = d.top();
  T.setTo(cv::Scalar(236, 236, 232));
  if (scene.table.size.x > 0 && scene.table.size.y > 0) {
    const auto fp = box_footprint_xy(scene.table);
    d.polygon(fp, kTable, kTableEdge, 1.0, 0);
    for (int k = int(std::ceil(tx_lo * 10 - 1e-9)); k <= int(std::floor(tx_hi * 10 + 1e-9)); ++k)
      cv::line(T, d.fx(k / 10.0, ty_lo), d.fx(k / 10.0, ty_hi), kTableGrid, 1, cv::LINE_AA, kShift);
    for (int k = int(std::ceil(ty_lo * 10 - 1e-9)); k <= int(std::floor(ty_hi * 10 + 1e-9)); ++k)
      cv::line(T, d.fx(tx_lo, k / 10.0), d.fx(tx_hi, k / 10.0), kTableGrid, 1, cv::LINE_AA, kShift);
    d.outline(fp, kTableEdge, 1);
  }
  // The world's axes, in the top view's upper left corner: x up (red), y left (green).
  {
    const cv::Point o(56, 50);
    cv::arrowedLine(T, o, o + cv::Point(0, -32), cv::Scalar(200, 60, 60), 2, cv::LINE_AA, 0, 0.25);
    cv::arrowedLine(T, o, o + cv::Point(-32, 0), cv::Scalar(60, 150, 60), 2, cv::LINE_AA, 0, 0.25);
    text(T, "x", o + cv::Point(6, -24), 0.45, cv::Scalar(200, 60, 60));
    text(T, "y", o + cv::Point(-30, 16), 0.45, cv::Scalar(60, 150, 60));
  }

  // Goal region: a translucent fill under everything, its outline over the boxes.
  for (const GoalRegion& g : scene.goals) d.polygon(goal_footprint_xy(g), kGoal, kGoal, 0.22, 0);

  // Obstacles, shaded by height, lowest first; the object on top.
  double h_max = 0.05;
  for (const Box& b : scene.obstacles) h_max = std::max(h_max, box_top_z(b));
  for (const Box& b : scene.objects) h_max = std::max(h_max, box_top_z(b));
  std::vector<const Box*> obs;
  for (const Box& b : scene.obstacles) obs.push_back(&b);
  std::stable_sort(obs.begin(), obs.end(), [](const Box* a, const Box* b) { return box_top_z(*a) < box_top_z(*b); });
  for (const Box* b : obs) {
    const cv::Scalar c = obstacle_color(box_top_z(*b) / h_max);
    d.polygon(box_footprint_xy(*b), c, darker(c, 0.6), 1.0, 1);
  }
  for (const Box& b : scene.objects) d.polygon(box_footprint_xy(b), kObject, darker(kObject, 0.5), 1.0, 1);
  for (const GoalRegion& g : scene.goals) d.outline(goal_footprint_xy(g), kGoal, 2);
  // Names just above (+x of) each box's footprint.
  auto label_above = [&](const Box& b, const std::string& name, const cv::Scalar& color) {
    if (name.empty()) return;
    const auto fp = box_footprint_xy(b);
    double x_max = -1e300;
    for (const Pt& q : fp) x_max = std::max(x_max, q[0]);
    const Pt at = d.px(x_max + 0.008, b.pose.position.y);
    text(T, name, {int(at[0]) - text_width(name, 0.4) / 2, int(at[1])}, 0.4, color);
  };
  for (size_t k = 0; k < scene.obstacles.size(); ++k)
    label_above(scene.obstacles[k], short_label(scene.obstacles[k], k), darker(obstacle_color(0.8), 0.8));
  for (const Box& b : scene.objects) label_above(b, b.name, darker(kObject, 0.7));
  for (size_t k = 0; k < scene.goals.size(); ++k) {
    const auto fp = goal_footprint_xy(scene.goals[k]);
    double x_max = -1e300;
    for (const Pt& q : fp) x_max = std::max(x_max, q[0]);
    const Pt at = d.px(x_max + 0.008, scene.goals[k].pose.position.y);
    const std::string name = "goal";
    text(T, name, {int(at[0]) - text_width(name, 0.4) / 2, int(at[1])}, 0.4, darker(kGoal, 0.8));
  }

  // Robots: a dark disc at the base with an arrow along the base's x axis.
  for (const RobotPlacement& r : scene.robots) {
    const Posed X = r.base.to_pose();
    const Vec3d p = r.base.position;
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
    const Vec3d ax = X.R.col(0);
    const double n = std::hypot(ax.x, ax.y);
    const Pt c = d.px(p.x, p.y);
    d.blended(0.85, [&](cv::Mat& m) {
      cv::circle(m, fixed(c[0], c[1]), int(std::lround(kBaseRadius * d.ppm * kOne)), kRobot, cv::FILLED, cv::LINE_AA, kShift);
    });
    if (n > 1e-9) {
      const double L = 0.12;
      cv::arrowedLine(T, d.fx(p.x, p.y), d.fx(p.x + L * ax.x / n, p.y + L * ax.y / n), cv::Scalar(255, 215, 60), 2,
                      cv::LINE_AA, kShift, 0.3);
    }
    const std::string name = r.name.empty() ? r.model : r.name;
    const Pt lab = d.px(p.x, p.y - kBaseRadius - 0.01);  // right of the disc (-y)
    text(T, name, {int(lab[0]), int(lab[1]) + 5}, 0.45, kInk);
  }
  cv::rectangle(C, d.top_rect, kTableEdge, 1);

  // Scale bar (10 cm) and orientation, under the top view.
  {
    const int len = int(std::lround(0.1 * d.ppm));
    const int y = scale_y + 10, x0 = kMargin;
    cv::rectangle(C, cv::Rect(x0, y - 3, len, 6), kInk, cv::FILLED);
    text(C, "10 cm", {x0 + len + 8, y + 5}, 0.45, kInk);
    const std::string orient = "top view, seen from above: +x up, +y left (world origin = table top centre)";
    text(C, orient, {x0 + len + 70, y + 5}, 0.45, kFaint);
  }

  // Legend, right of the top view.
  {
    int x = kMargin + top_w + 20, y = top_y + 4;
    auto swatch = [&](const cv::Scalar& fill, const cv::Scalar& edge, const std::string& label, bool outline_only = false) {
      if (outline_only) {
        cv::Mat r = C(cv::Rect(x, y, 26, 16));
        cv::Mat over = r.clone();
        over.setTo(fill);
        cv::addWeighted(over, 0.22, r, 0.78, 0, r);
      } else {
        cv::rectangle(C, cv::Rect(x, y, 26, 16), fill, cv::FILLED);
      }
      cv::rectangle(C, cv::Rect(x, y, 26, 16), edge, outline_only ? 2 : 1);
      text(C, label, {x + 36, y + 13}, 0.5, kInk);
      y += 26;
    };
    text(C, "legend", {x, y + 12}, 0.55, kInk, 1);
    y += 24;
    swatch(kTable, kTableEdge, "table (grid 10 cm)");
    // Obstacles: a gradient from low to tall.
    {
      for (int k = 0; k < 26; ++k) cv::line(C, {x + k, y}, {x + k, y + 15}, obstacle_color(k / 25.0), 1);
      cv::rectangle(C, cv::Rect(x, y, 26, 16), darker(obstacle_color(0.5), 0.6), 1);
      text(C, "obstacles: light low, dark tall", {x + 36, y + 13}, 0.5, kInk);
      y += 20;
      text(C, "(0 to " + fmt("%.0f", h_max * 100) + " cm)", {x + 36, y + 13}, 0.45, kFaint);
      y += 26;
    }
    swatch(kObject, darker(kObject, 0.5), scene.objects.size() > 1 ? "objects (initial poses)" : "object (initial pose)");
    if (!scene.goals.empty()) swatch(kGoal, kGoal, "goal region", true);
    {
      cv::circle(C, {x + 13, y + 8}, 8, kRobot, cv::FILLED, cv::LINE_AA);
      cv::arrowedLine(C, {x + 13, y + 8}, {x + 13, y - 4}, cv::Scalar(255, 215, 60), 2, cv::LINE_AA, 0, 0.35);
      text(C, "robot base, arrow = its x axis", {x + 36, y + 13}, 0.5, kInk);
      y += 26;
    }
    y += 6;
    // Obstacle list: name, size, height.
    for (size_t i = 0; i < scene.obstacles.size(); ++i) {
      const Box* b = &scene.obstacles[i];
      if (y > top_y + top_h - 14) break;
      const std::string label = short_label(*b, i);
      const std::string name = label == b->name ? label : label + " " + b->name;
      const std::string line = name + ": " + fmt("%.0f", b->size.x * 100) + " x " + fmt("%.0f", b->size.y * 100) +
                               " cm, " + fmt("%.0f", box_top_z(*b) * 100) + " cm tall";
      cv::rectangle(C, cv::Rect(x + 6, y + 3, 12, 10), obstacle_color(box_top_z(*b) / h_max), cv::FILLED);
      text(C, line, {x + 36, y + 13}, 0.42, kFaint);
      y += 18;
    }
    d.note_at = {x, y + 22};
    d.note_right = width - kMargin;
  }

  // tau: the four channels side by side, nearest-neighbour upscaled, viridis.
  {
    double dmin = 1e300, dmax = -1e300;
    for (int i = 0; i < Tau::kHeight; ++i)
      for (int j = 0; j < Tau::kWidth; ++j) {
        dmin = std::min(dmin, double(tau.at(Tau::kDepth, i, j)));
        dmax = std::max(dmax, double(tau.at(Tau::kDepth, i, j)));
      }
    // Depth maps over [camera height - h_max, camera height]: bright = near (tall), dark = table.
    const double d_far = cam.height, d_near = cam.height - h_max;
    text(C, "tau: 4 x 64 x 128 (depth + 3 masks), the camera looks straight down, same orientation as the top view",
         {kMargin, tau_head_y}, 0.5, kInk);
    const bool assembly = scene.task == "assembly";  // channel 2 holds the second object (docs/tau.md)
    const char* names[4] = {"0 depth", assembly ? "1 object 1 mask" : "1 object mask",
                            assembly ? "2 object 2 mask" : "2 goal mask", "3 obstacle mask"};
    for (int c = 0; c < 4; ++c) {
      const int x0 = kMargin + c * (pw + gap);
      cv::Mat small(Tau::kHeight, Tau::kWidth, CV_8UC3);
      for (int i = 0; i < Tau::kHeight; ++i)
        for (int j = 0; j < Tau::kWidth; ++j) {
          const double v = tau.at(c, i, j);
          small.at<cv::Vec3b>(i, j) = c == 0 ? viridis((d_far - v) / (d_far - d_near)) : viridis(v);
        }
      cv::Mat big;
      cv::resize(small, big, cv::Size(pw, ph), 0, 0, cv::INTER_NEAREST);
      big.copyTo(C(cv::Rect(x0, panel_y, pw, ph)));
      cv::rectangle(C, cv::Rect(x0 - 1, panel_y - 1, pw + 2, ph + 2), kFaint, 1);
      text(C, names[c], {x0, panel_y + ph + 18}, 0.5, kInk);
      std::string sub = c == 0 ? fmt("%.2f", dmin) + " .. " + fmt("%.2f", dmax) + " m, bright = near" : "yellow = 1, purple = 0";
      text(C, sub, {x0, panel_y + ph + 34}, 0.4, kFaint);
    }
  }
}

ScenePicture::~ScenePicture() = default;
ScenePicture::ScenePicture(ScenePicture&&) noexcept = default;
ScenePicture& ScenePicture::operator=(ScenePicture&&) noexcept = default;

int ScenePicture::width() const { return impl_->canvas.cols; }
int ScenePicture::height() const { return impl_->canvas.rows; }

std::array<double, 2> ScenePicture::top_view_pixel(const Vec3d& p_W) const {
  const Pt p = impl_->px(p_W.x, p_W.y);
  return {p[0] + impl_->top_rect.x, p[1] + impl_->top_rect.y};
}

std::array<int, 4> ScenePicture::top_view_rect() const {
  const cv::Rect& r = impl_->top_rect;
  return {r.x, r.y, r.width, r.height};
}

void ScenePicture::draw_sphere_top(const Vec3d& p_W, double radius, Rgb color, double alpha) {
  DGCS_CHECK(std::isfinite(p_W.x) && std::isfinite(p_W.y) && std::isfinite(radius) && radius >= 0,
             "draw_sphere_top: the centre must be finite and the radius finite and >= 0");
  Impl& d = *impl_;
  const cv::Point c = d.fx(p_W.x, p_W.y);
  const int r = int(std::lround(std::min(radius * d.ppm, 1e5) * kOne));
  const cv::Scalar fill = scalar(color);
  d.blended(alpha, [&](cv::Mat& m) {
    cv::circle(m, c, r, fill, cv::FILLED, cv::LINE_AA, kShift);
    cv::circle(m, c, r, darker(fill, 0.6), 1, cv::LINE_AA, kShift);
  });
}

void ScenePicture::draw_box_top(const Box& box, Rgb color, double alpha) {
  const cv::Scalar fill = scalar(color);
  impl_->polygon(box_footprint_xy(box), fill, darker(fill, 0.6), alpha, 1);
}

void ScenePicture::draw_box_top(const Posed& X_WB, const Vec3d& size, Rgb color, double alpha) {
  Box b;
  b.pose.position = X_WB.p;
  b.pose.quat_wxyz = to_quat(X_WB.R);
  b.size = size;
  draw_box_top(b, color, alpha);
}

void ScenePicture::draw_segment_top(const Vec3d& a_W, const Vec3d& b_W, Rgb color, double width_m, double alpha) {
  DGCS_CHECK(std::isfinite(a_W.x) && std::isfinite(a_W.y) && std::isfinite(b_W.x) && std::isfinite(b_W.y) &&
                 std::isfinite(width_m) && width_m >= 0,
             "draw_segment_top: the end points must be finite and the width finite and >= 0");
  Impl& d = *impl_;
  const int w = std::clamp(int(std::lround(width_m * d.ppm)), 1, 255);
  d.blended(alpha, [&](cv::Mat& m) {
    cv::line(m, d.fx(a_W.x, a_W.y), d.fx(b_W.x, b_W.y), scalar(color), w, cv::LINE_AA, kShift);
  });
}

void ScenePicture::draw_text_top(const Vec3d& p_W, const std::string& s, Rgb color) {
  DGCS_CHECK(std::isfinite(p_W.x) && std::isfinite(p_W.y), "draw_text_top: the point must be finite");
  Impl& d = *impl_;
  const Pt p = d.px(p_W.x, p_W.y);
  cv::Mat t = d.top();
  text(t, s, {int(std::lround(p[0])) - text_width(s, 0.45) / 2, int(std::lround(p[1])) + 5}, 0.45, scalar(color));
}

void ScenePicture::add_note(const std::string& line) {
  Impl& d = *impl_;
  if (d.note_at.y > d.canvas.rows - 4) return;  // no room left
  text(d.canvas, line, d.note_at, 0.45, kInk);
  d.note_at.y += 18;
}

std::vector<std::uint8_t> ScenePicture::rgb() const {
  const cv::Mat& m = impl_->canvas;
  std::vector<std::uint8_t> out(size_t(m.rows) * size_t(m.cols) * 3);
  for (int r = 0; r < m.rows; ++r) std::copy(m.ptr<std::uint8_t>(r), m.ptr<std::uint8_t>(r) + size_t(m.cols) * 3, out.data() + size_t(r) * m.cols * 3);
  return out;
}

std::string ScenePicture::encode_png() const {
  const std::vector<std::uint8_t> px = rgb();
  return dgcs::encode_png(width(), height(), 3, px.data());
}

void ScenePicture::save_png(const std::string& path) const {
  const std::vector<std::uint8_t> px = rgb();
  write_png(path, width(), height(), 3, px.data());
}

}  // namespace dgcs
