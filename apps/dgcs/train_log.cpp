#include "train_log.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "cli.h"
#include "dgcs/error.h"
#include "dgcs/io/png.h"

namespace dgcs::cli {

namespace fs = std::filesystem;

// One CSV row: the step's losses (nan on row 0, before training) and the held-out metric (nan
// on the steps without an evaluation).
std::string csv_row(long long step, const dgcs::nn::GanStepLog* l, const dgcs::nn::HeldOutMetric* h) {
  char a[512] = "nan,nan,nan,nan,nan,nan,nan,nan", b[128] = "nan,nan,nan";
  if (l)
    std::snprintf(a, sizeof a, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", l->critic.loss, l->critic.d_real, l->critic.d_fake, l->critic.gp,
                  l->critic.grad_norm, l->gen_loss, l->gen_adversarial, l->gen_analytic);
  if (h) std::snprintf(b, sizeof b, "%.9g,%.9g,%.9g", h->mean_sq, h->median_max_violation, h->feasible_fraction);
  return std::to_string(step) + "," + a + "," + b + "\n";
}
const char* const kCsvHeader =
    "step,critic_loss,d_real,d_fake,gp,grad_norm,gen_loss,gen_adversarial,gen_analytic,heldout_mean_sq,heldout_median_max_violation,"
    "heldout_feasible\n";

// The loss log as a picture: five panels stacked, each over its own range (no labels: the CSV has
// the numbers), x = the CSV row: critic loss (red), generator adversarial term (blue), the training
// batches' analytic term (green), the held-out mean ||phi||^2 (purple) and median max violation
// (orange), the last two drawn through their evaluation steps only.
void plot_losses(const std::string& path, const std::string& csv) {
  constexpr int kPanels = 5;
  const int columns[kPanels] = {1, 7, 8, 9, 10};
  std::vector<std::vector<double>> series(kPanels);
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::istringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) v.push_back(std::strtod(cell.c_str(), nullptr));
    if (v.size() < 9) continue;
    v.resize(12, std::nan(""));
    for (int k = 0; k < kPanels; ++k) series[size_t(k)].push_back(v[size_t(columns[k])]);
  }
  const int W = 640, P = 160, H = kPanels * P;
  std::vector<std::uint8_t> px(size_t(W) * H * 3, 255);
  auto put = [&](int x, int y, const std::uint8_t* c) {
    if (x < 0 || x >= W || y < 0 || y >= H) return;
    std::uint8_t* q = &px[(size_t(y) * W + size_t(x)) * 3];
    q[0] = c[0]; q[1] = c[1]; q[2] = c[2];
  };
  const std::uint8_t colors[kPanels][3] = {{200, 30, 30}, {30, 60, 200}, {20, 150, 40}, {130, 40, 170}, {230, 120, 0}},
                     frame[3] = {160, 160, 160};
  for (int k = 0; k < kPanels; ++k) {
    const int top = k * P + 6, bottom = (k + 1) * P - 6, left = 6, right = W - 7;
    for (int x = left; x <= right; ++x) { put(x, top, frame); put(x, bottom, frame); }
    for (int y = top; y <= bottom; ++y) { put(left, y, frame); put(right, y, frame); }
    const auto& v = series[size_t(k)];
    double lo = 0, hi = 0;
    bool any = false;
    for (double a : v)
      if (std::isfinite(a)) { lo = any ? std::min(lo, a) : a; hi = any ? std::max(hi, a) : a; any = true; }
    if (!any) continue;
    if (hi - lo < 1e-12) { lo -= 1; hi += 1; }
    int px_prev = -1, py_prev = -1;
    for (size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i])) continue;
      const int x = left + 2 + int(double(right - left - 4) * (v.size() > 1 ? double(i) / double(v.size() - 1) : 0.5));
      const int y = bottom - 2 - int(double(bottom - top - 4) * (v[i] - lo) / (hi - lo));
      if (px_prev >= 0) {
        const int steps = std::max(std::abs(x - px_prev), std::abs(y - py_prev));
        for (int t = 0; t <= steps; ++t)
          put(px_prev + (x - px_prev) * t / std::max(steps, 1), py_prev + (y - py_prev) * t / std::max(steps, 1), colors[k]);
      } else {
        put(x, y, colors[k]);
      }
      if (k >= 3)  // the sparse held-out points, as dots
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) put(x + dx, y + dy, colors[k]);
      px_prev = x;
      py_prev = y;
    }
  }
  dgcs::write_png(path, W, H, 3, px.data());
}

// A path we are about to write: its folder must exist and be writable, and it must not be a folder.
void check_writable(const std::string& option, const std::string& p) {
  using dgcs::Error;
  if (p.empty()) throw dgcs::cli::UsageError{option + ": an empty path"};
  const fs::path parent = fs::path(p).parent_path().empty() ? fs::path(".") : fs::path(p).parent_path();
  if (!fs::is_directory(parent)) throw Error(option + " '" + p + "': the folder '" + parent.string() + "' does not exist");
  if (fs::is_directory(p)) throw Error(option + " '" + p + "': is a folder");
  if (::access(parent.c_str(), W_OK) != 0) throw Error(option + " '" + p + "': the folder '" + parent.string() + "' is not writable");
}

}  // namespace dgcs::cli
