// The paper's Fig. 6 from bench_trials reports: a histogram of the per-instance mean number of
// trials needed to solve a test instance, one panel per task (in the order first seen), one bar
// colour per seeder (Deep green, Rand Data orange, Rand blue; a second deep report, e.g. an
// untrained control, grey), x = trials 1 .. max (bins of the rounded mean,
// "histogram_mean_trials"), y = the fraction of the task's test instances. Under each panel the
// bin numbers; in its top-left corner the task's mean trials per seeder, each in its colour
// (digits only: a 3 x 5 pixel font, scaled). With --cumulative C.png also the paper's Fig. 7: per
// task the fraction of (instance, repeat) pairs solved within k trials, k = 1 .. max, one line per
// seeder in the same colours (from "per_instance_first_trial"). A plain program, not a Google
// Benchmark.
//   bench_trials_plot --out F.png [--cumulative C.png] REPORT.json [REPORT.json ...]
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dgcs/error.h"
#include "dgcs/io/png.h"

namespace {

using nlohmann::json;

// 3 x 5 digits, '.', '+', '-': rows top to bottom, 3 bits each (MSB left).
const std::map<char, std::array<int, 5>>& font() {
  static const std::map<char, std::array<int, 5>> f = {
      {'0', {7, 5, 5, 5, 7}}, {'1', {2, 6, 2, 2, 7}}, {'2', {7, 1, 7, 4, 7}}, {'3', {7, 1, 7, 1, 7}},
      {'4', {5, 5, 7, 1, 1}}, {'5', {7, 4, 7, 1, 7}}, {'6', {7, 4, 7, 5, 7}}, {'7', {7, 1, 1, 1, 1}},
      {'8', {7, 5, 7, 5, 7}}, {'9', {7, 5, 7, 1, 7}}, {'.', {0, 0, 0, 0, 2}}, {'+', {0, 2, 7, 2, 0}},
      {'-', {0, 0, 7, 0, 0}},  {' ', {0, 0, 0, 0, 0}}};
  return f;
}

struct Canvas {
  int w, h;
  std::vector<std::uint8_t> px;
  Canvas(int w_, int h_) : w(w_), h(h_), px(size_t(w_) * size_t(h_) * 3, 255) {}
  void put(int x, int y, const std::uint8_t* c) {
    if (x < 0 || x >= w || y < 0 || y >= h) return;
    std::uint8_t* q = &px[(size_t(y) * size_t(w) + size_t(x)) * 3];
    q[0] = c[0], q[1] = c[1], q[2] = c[2];
  }
  void rect(int x0, int y0, int x1, int y1, const std::uint8_t* c) {
    for (int y = std::min(y0, y1); y <= std::max(y0, y1); ++y)
      for (int x = std::min(x0, x1); x <= std::max(x0, x1); ++x) put(x, y, c);
  }
  void text(int x, int y, const std::string& s, const std::uint8_t* c, int scale = 3) {
    for (char ch : s) {
      const auto it = font().find(ch);
      if (it != font().end())
        for (int r = 0; r < 5; ++r)
          for (int b = 0; b < 3; ++b)
            if (it->second[size_t(r)] & (4 >> b)) rect(x + b * scale, y + r * scale, x + b * scale + scale - 1, y + r * scale + scale - 1, c);
      x += 4 * scale;
    }
  }
};

int run(int argc, char** argv) {
  std::string out, cumulative;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out = argv[++i];
    else if (a == "--cumulative" && i + 1 < argc) cumulative = argv[++i];
    else files.push_back(a);
  }
  if (out.empty() || files.empty())
    throw dgcs::Error("usage: bench_trials_plot --out F.png [--cumulative C.png] REPORT.json [REPORT.json ...]");
  std::vector<std::string> tasks;
  std::map<std::string, std::map<std::string, json>> by;  // task -> seeder -> report
  int max_trials = 1;
  for (const auto& f : files) {
    std::ifstream in(f);
    if (!in) throw dgcs::Error(f + ": cannot read");
    std::stringstream ss;
    ss << in.rdbuf();
    const json r = json::parse(ss.str());
    const std::string t = r.at("task");
    std::string s = r.at("seeder");
    if (s == "deep" && by[t].count("deep")) s = "deep-2";  // a second deep report (a control)
    if (by[t].count(s)) throw dgcs::Error(f + ": a second " + s + " report for task " + t);
    if (std::find(tasks.begin(), tasks.end(), t) == tasks.end()) tasks.push_back(t);
    by[t][s] = r;
    max_trials = std::max(max_trials, r.at("trials").get<int>());
  }
  const std::vector<std::string> seeders = {"deep", "deep-2", "rand-data", "rand"};
  const std::uint8_t orange[3] = {230, 120, 20}, blue[3] = {40, 90, 200}, grey[3] = {150, 150, 150},
                     green[3] = {30, 150, 60}, axis[3] = {60, 60, 60}, light[3] = {225, 225, 225};
  const auto colour = [&](const std::string& s) -> const std::uint8_t* {
    return s == "deep" ? green : s == "rand-data" ? orange : s == "rand" ? blue : grey;
  };
  const int panel_w = 760, panel_h = 260, margin = 50;
  Canvas c(panel_w, int(tasks.size()) * panel_h);
  // a panel's frame: gridlines at 0, 25, 50, 75, 100 %, the y labels 0 and 1, the axes
  const auto frame = [&](Canvas& cv, int top, int bottom, int left, int right) {
    for (int k = 0; k <= 4; ++k) {
      const int y = bottom - (bottom - top) * k / 4;
      cv.rect(left, y, right, y, light);
    }
    cv.text(4, top - 8, "1", axis, 2);
    cv.text(4, bottom - 8, "0", axis, 2);
    cv.rect(left, top, left, bottom, axis);
    cv.rect(left, bottom, right, bottom, axis);
  };
  for (size_t p = 0; p < tasks.size(); ++p) {
    const int top = int(p) * panel_h + 50, bottom = int(p + 1) * panel_h - 40, left = margin, right = panel_w - 20;
    frame(c, top, bottom, left, right);
    const double bin_w = double(right - left) / max_trials;
    int legend_x = left + 8;
    for (size_t si = 0; si < seeders.size(); ++si) {
      const auto it = by[tasks[p]].find(seeders[si]);
      if (it == by[tasks[p]].end()) continue;
      const json& r = it->second;
      const std::uint8_t* col = colour(seeders[si]);
      const double n = r.at("test_instances").get<double>();
      for (auto b = r.at("histogram_mean_trials").begin(); b != r.at("histogram_mean_trials").end(); ++b) {
        const int bin = std::stoi(b.key());
        const double frac = b.value().get<double>() / n;
        const int x0 = left + int(bin_w * (bin - 1) + bin_w * (0.08 + 0.21 * double(si)));
        const int x1 = x0 + int(bin_w * 0.19);
        c.rect(x0, bottom - int(frac * (bottom - top)), x1, bottom - 1, col);
      }
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.2f+-%.2f", r.at("mean_trials").get<double>(),
                    r.at("mean_trials_std_over_instances").get<double>());
      c.text(legend_x, int(p) * panel_h + 12, buf, col, 3);
      legend_x += 180;
    }
    for (int bin = 1; bin <= max_trials; ++bin)
      c.text(left + int(bin_w * (bin - 0.5)) - (bin >= 10 ? 10 : 4), bottom + 8, std::to_string(bin), axis, 3);
  }
  dgcs::write_png(out, c.w, c.h, 3, c.px.data());
  std::printf("wrote %s: %zu task panel(s)\n", out.c_str(), tasks.size());
  if (cumulative.empty()) return 0;

  // Fig. 7: solved within k trials, k = 1 .. max_trials; y from 0 to 1
  Canvas cc(panel_w, int(tasks.size()) * panel_h);
  for (size_t p = 0; p < tasks.size(); ++p) {
    const int top = int(p) * panel_h + 50, bottom = int(p + 1) * panel_h - 40, left = margin, right = panel_w - 20;
    frame(cc, top, bottom, left, right);
    const double step = max_trials > 1 ? double(right - left - 20) / (max_trials - 1) : 0.0;
    int legend_x = left + 8;
    for (const auto& sd : seeders) {
      const auto it = by[tasks[p]].find(sd);
      if (it == by[tasks[p]].end()) continue;
      const json& r = it->second;
      if (!r.contains("per_instance_first_trial"))
        throw dgcs::Error("--cumulative: the " + sd + " report of " + tasks[p] + " has no per_instance_first_trial (an older bench_trials)");
      std::vector<int> firsts;
      for (const auto& inst : r.at("per_instance_first_trial"))
        for (const auto& v : inst) firsts.push_back(v.get<int>());
      if (firsts.empty()) continue;
      const std::uint8_t* col = colour(sd);
      int px = -1, py = -1;
      for (int k = 1; k <= max_trials; ++k) {
        const double frac = double(std::count_if(firsts.begin(), firsts.end(), [k](int f) { return f >= 1 && f <= k; })) /
                            double(firsts.size());
        const int x = left + 10 + int(step * (k - 1)), y = bottom - int(frac * (bottom - top));
        cc.rect(x - 3, y - 3, x + 3, y + 3, col);
        if (px >= 0)  // the segment from the previous point, as dots
          for (int t = 1; t < 16; ++t) cc.rect(px + (x - px) * t / 16 - 1, py + (y - py) * t / 16 - 1, px + (x - px) * t / 16 + 1, py + (y - py) * t / 16 + 1, col);
        px = x, py = y;
      }
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.2f", r.at("solved_within_trials_mean").get<double>());
      cc.text(legend_x, int(p) * panel_h + 12, buf, col, 3);
      legend_x += 120;
    }
    for (int k = 1; k <= max_trials; ++k)
      cc.text(left + 10 + int(step * (k - 1)) - (k >= 10 ? 10 : 4), bottom + 8, std::to_string(k), axis, 3);
  }
  dgcs::write_png(cumulative, cc.w, cc.h, 3, cc.px.data());
  std::printf("wrote %s: %zu task panel(s), solved within k trials\n", cumulative.c_str(), tasks.size());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_trials_plot: %s\n", e.what());
    return 1;
  }
}
