// Scene files (docs/scene-format.md): a strict loader and an exact writer.
//
// Loading runs in two steps. (1) A SAX handler builds the JSON tree while it tracks the path of
// every value, so that what the parser alone would report without a location (duplicate keys,
// numbers that overflow a double) is reported with the field's path, and nesting is bounded.
// (2) A validator walks the tree against the schema and fills a local Scene, which is returned
// only when every field has passed: nothing is half-loaded.
#include "dgcs/io/scene_json.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"

namespace dgcs {
namespace {

using json = nlohmann::json;

constexpr std::size_t kMaxTextBytes = 4u << 20;  // 4 MiB; a full scene is ~100 KiB
constexpr std::size_t kMaxDepth = 16;            // a valid scene nests 5 deep
constexpr std::size_t kMaxEntries = 64;          // robots, obstacles, objects, goals
constexpr std::size_t kMaxNameLength = 64;
constexpr double kMaxAbsPosition = 100.0;        // m
constexpr double kMaxSize = 20.0;                // m
constexpr double kQuatNormTolerance = 1e-6;
constexpr const char* kFormat = "dgcs-scene";
constexpr const char* kUnits = "m, rad";
const char* const kKnownTasks[] = {"pick-place", "assembly", "handover"};
const char* const kKnownModels[] = {"panda"};
const char* const kKnownDifficulties[] = {"easy", "hard", "none"};
// Geometry (check_geometry): lengths within kGeomTol m count as equal; a rotation is "about the
// vertical only" when R_zz >= 1 - kUprightTol.
constexpr double kGeomTol = 1e-6;
constexpr double kUprightTol = 1e-9;
constexpr double kFixedBaseEdge = 0.20;   // a fixed robot's link0 within this of the table's edge
constexpr double kMobileBaseRadius = 0.25;  // a mobile base's disc (core/include/dgcs/problem/mobile_rows.h)
constexpr double kMobileBaseMaxEdge = 0.60; // a mobile nominal base's link0 at most this off the table

// ---- formatting -------------------------------------------------------------------------------

// The shortest decimal text that reads back as exactly `v` (std::to_chars is locale-free).
// Always carries a '.' or an exponent so that it reads back as a floating-point number
// ("-0.0" keeps its sign). `v` must be finite.
std::string format_double(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, res.ptr);
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

// A number for a message: shortest round-trip text, also for non-finite values.
std::string show_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

// A JSON string literal (escaped; invalid UTF-8 replaced, never thrown on).
std::string quote(const std::string& s) {
  return json(s).dump(-1, ' ', false, json::error_handler_t::replace);
}

// A string value for a message: quoted, cut after 60 characters.
std::string show_string(const std::string& s) {
  if (s.size() <= 60) return quote(s);
  return quote(s.substr(0, 60)) + "...";
}

const char* type_name(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return "null";
    case json::value_t::object: return "object";
    case json::value_t::array: return "array";
    case json::value_t::string: return "string";
    case json::value_t::boolean: return "boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return "integer";
    case json::value_t::number_float: return "number";
    default: return "binary";
  }
}

// A value for a message: numbers and strings as themselves, others by type.
std::string show_value(const json& j) {
  switch (j.type()) {
    case json::value_t::number_integer: return std::to_string(j.get<std::int64_t>());
    case json::value_t::number_unsigned: return std::to_string(j.get<std::uint64_t>());
    case json::value_t::number_float: {
      const double v = j.get<double>();
      return std::isfinite(v) ? format_double(v) : show_number(v);
    }
    case json::value_t::string: return show_string(j.get_ref<const std::string&>());
    case json::value_t::boolean: return j.get<bool>() ? "true" : "false";
    case json::value_t::null: return "null";
    case json::value_t::object: return "an object";
    case json::value_t::array: return "an array";
    default: return type_name(j);
  }
}

bool is_plain_key(const std::string& key) {
  if (key.empty()) return false;
  for (const unsigned char c : key)
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-'))
      return false;
  return true;
}

// Paths as in the messages: `obstacles[2].size[1]`; keys that are not plain are quoted:
// `objects[0]["we ird"]`.
std::string child_path(const std::string& path, const std::string& key) {
  if (!is_plain_key(key)) return path + "[" + show_string(key) + "]";
  return path.empty() ? key : path + "." + key;
}
std::string index_path(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

// The root's path is empty; messages call it "scene".
std::string label(const std::string& path) { return path.empty() ? std::string("scene") : path; }

[[noreturn]] void fail(const std::string& path, const std::string& message) { throw Error(label(path) + ": " + message); }

// ---- step 1: text -> JSON tree ----------------------------------------------------------------

class TreeBuilder {
 public:
  using number_integer_t = json::number_integer_t;
  using number_unsigned_t = json::number_unsigned_t;
  using number_float_t = json::number_float_t;
  using string_t = json::string_t;
  using binary_t = json::binary_t;

  json root;
  std::string error;  // set when a handler stopped the parse

  bool null() { return add(json(nullptr)); }
  bool boolean(bool v) { return add(json(v)); }
  bool number_integer(number_integer_t v) { return add(json(v)); }
  bool number_unsigned(number_unsigned_t v) { return add(json(v)); }
  bool number_float(number_float_t v, const string_t& text) {
    if (!std::isfinite(v)) return stop(pending_path() + ": number " + show_string(text) + " is not finite");
    return add(json(v));
  }
  bool string(string_t& v) { return add(json(std::move(v))); }
  bool binary(binary_t&) { return stop(pending_path() + ": binary values are not JSON"); }

  bool start_object(std::size_t) { return open(json::object()); }
  bool key(string_t& k) {
    Frame& f = frames_.back();
    if (f.value->contains(k)) return stop(label(child_path(path_of(frames_.size() - 1), k)) + ": duplicate key");
    f.key = std::move(k);
    return true;
  }
  bool end_object() { frames_.pop_back(); return true; }
  bool start_array(std::size_t) { return open(json::array()); }
  bool end_array() { frames_.pop_back(); return true; }

  bool parse_error(std::size_t position, const std::string& last_token, const nlohmann::detail::exception& ex) {
    if (ex.id == 406) {  // out_of_range.406: a number that overflows a double
      error = pending_path() + ": number " + show_string(last_token) + " is not finite (overflows a double)";
      return false;
    }
    // nlohmann quotes the bytes it read last, which may be anything: keep messages printable ASCII.
    std::string what;
    for (const unsigned char c : std::string(ex.what())) {
      if (c >= 0x20 && c < 0x7f) {
        what += char(c);
      } else {
        static const char hex[] = "0123456789abcdef";
        what += "\\x";
        what += hex[c >> 4];
        what += hex[c & 15];
      }
    }
    // Drop nlohmann's "[json.exception.parse_error.101] " tag; keep its line/column and reason.
    if (!what.empty() && what[0] == '[') {
      const std::size_t close = what.find("] ");
      if (close != std::string::npos) what = what.substr(close + 2);
    }
    // "parse error at line L, column C: REASON" -> "(line L, column C): REASON"
    std::string where;
    const std::string tag = "parse error at ";
    if (what.compare(0, tag.size(), tag) == 0) {
      const std::size_t colon = what.find(": ", tag.size());
      if (colon != std::string::npos) {
        where = " (" + what.substr(tag.size(), colon - tag.size()) + ")";
        what = what.substr(colon + 2);
      }
    }
    error = "JSON syntax error at byte " + std::to_string(position) + where + ": " + what;
    return false;
  }

 private:
  struct Frame {
    json* value;      // an object or array under construction
    std::string key;  // objects: the key of the value being read
  };
  std::vector<Frame> frames_;

  bool stop(std::string message) {
    error = std::move(message);
    return false;
  }

  // The path of the value that the first n frames lead to. Each frame contributes the segment
  // of its child now being read: for an array, the last element added, except in the top frame,
  // whose next element is not added yet; for an object, the last key read.
  std::string path_of(std::size_t n) const {
    std::string p;
    for (std::size_t i = 0; i < n; ++i) {
      const Frame& f = frames_[i];
      if (f.value->is_array()) {
        const std::size_t size = f.value->size();
        p = index_path(p, i + 1 == frames_.size() ? size : size - 1);
      } else {
        p = child_path(p, f.key);
      }
    }
    return p;
  }
  // The path of the value about to be read.
  std::string pending_path() const { return label(path_of(frames_.size())); }

  json* place(json&& v) {
    if (frames_.empty()) {
      root = std::move(v);
      return &root;
    }
    Frame& f = frames_.back();
    if (f.value->is_array()) {
      f.value->push_back(std::move(v));
      return &f.value->back();
    }
    json& slot = (*f.value)[f.key];
    slot = std::move(v);
    return &slot;
  }
  bool add(json&& v) {
    place(std::move(v));
    return true;
  }
  bool open(json&& v) {
    if (frames_.size() >= kMaxDepth)
      return stop(pending_path() + ": nested deeper than " + std::to_string(kMaxDepth) + " levels");
    json* p = place(std::move(v));
    frames_.push_back({p, {}});
    return true;
  }
};

json parse_tree(const std::string& text) {
  if (text.size() > kMaxTextBytes)
    throw Error("scene: the text has " + std::to_string(text.size()) + " bytes, more than the limit of " +
                std::to_string(kMaxTextBytes));
  TreeBuilder builder;
  const bool ok = json::sax_parse(text, &builder, json::input_format_t::json, /*strict=*/true,
                                  /*ignore_comments=*/false);
  if (!ok) {
    if (builder.error.empty()) builder.error = "scene: JSON parse stopped";
    throw Error(builder.error);
  }
  return std::move(builder.root);
}

// ---- step 2: JSON tree -> Scene ---------------------------------------------------------------

// Requires `j` to be an object with exactly `keys`: unknown keys and missing keys are refused.
void expect_keys(const json& j, const std::string& path, std::initializer_list<const char*> keys) {
  if (!j.is_object()) fail(path, std::string("must be an object, got ") + show_value(j));
  for (const auto& item : j.items()) {
    bool known = false;
    for (const char* k : keys) known = known || item.key() == k;
    if (!known) {
      std::string list;
      for (const char* k : keys) list += std::string(list.empty() ? "" : ", ") + k;
      fail(child_path(path, item.key()), "unknown key (expected: " + list + ")");
    }
  }
  for (const char* k : keys)
    if (!j.contains(k)) fail(child_path(path, k), "missing");
}

const json& array_of(const json& j, const std::string& path, std::size_t max_size) {
  if (!j.is_array()) fail(path, std::string("must be an array, got ") + show_value(j));
  if (j.size() > max_size)
    fail(path, "at most " + std::to_string(max_size) + " entries, got " + std::to_string(j.size()));
  return j;
}

const json& array_exact(const json& j, const std::string& path, std::size_t n) {
  if (!j.is_array()) fail(path, std::string("must be an array of ") + std::to_string(n) + " numbers, got " + show_value(j));
  if (j.size() != n)
    fail(path, "must have exactly " + std::to_string(n) + " elements, got " + std::to_string(j.size()));
  return j;
}

double number(const json& j, const std::string& path) {
  if (!j.is_number()) fail(path, std::string("must be a number, got ") + show_value(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "must be finite, got " + show_number(v));
  return v;
}

std::string string_value(const json& j, const std::string& path) {
  if (!j.is_string()) fail(path, std::string("must be a string, got ") + show_value(j));
  return j.get<std::string>();
}

bool bool_value(const json& j, const std::string& path) {
  if (!j.is_boolean()) fail(path, std::string("must be true or false, got ") + show_value(j));
  return j.get<bool>();
}

double position_component(const json& j, const std::string& path) {
  const double v = number(j, path);
  if (!(std::fabs(v) <= kMaxAbsPosition)) fail(path, "must be within [-100, 100] m, got " + show_number(v));
  return v;
}

double size_component(const json& j, const std::string& path) {
  const double v = number(j, path);
  if (!(v > 0)) fail(path, "must be > 0, got " + show_number(v));
  if (!(v <= kMaxSize)) fail(path, "must be <= 20 m, got " + show_number(v));
  return v;
}

PoseWxyz pose_value(const json& j, const std::string& path) {
  expect_keys(j, path, {"position", "quat_wxyz"});
  PoseWxyz pose;
  const std::string pp = child_path(path, "position");
  const json& p = array_exact(j["position"], pp, 3);
  for (std::size_t i = 0; i < 3; ++i) pose.position[int(i)] = position_component(p[i], index_path(pp, i));
  const std::string qp = child_path(path, "quat_wxyz");
  const json& q = array_exact(j["quat_wxyz"], qp, 4);
  double c[4];
  for (std::size_t i = 0; i < 4; ++i) c[i] = number(q[i], index_path(qp, i));
  pose.quat_wxyz = {c[0], c[1], c[2], c[3]};  // a norm that overflows is inf: refused below
  const double n = std::sqrt(norm2(pose.quat_wxyz));
  if (!(std::fabs(n - 1.0) <= kQuatNormTolerance))
    fail(qp, "must be a unit quaternion (norm within 1e-6 of 1), got norm " + show_number(n));
  return pose;
}

class NameRegistry {
 public:
  std::string check(const json& j, const std::string& path) {
    std::string name = string_value(j, path);
    if (name.empty()) fail(path, "must not be empty");
    if (name.size() > kMaxNameLength)
      fail(path, "must have at most " + std::to_string(kMaxNameLength) + " characters, got " + std::to_string(name.size()));
    for (const unsigned char c : name)
      if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.'))
        fail(path, "must consist of letters, digits, '_', '-' and '.', got " + show_string(name));
    const auto [it, inserted] = seen_.emplace(name, path);
    if (!inserted) fail(path, "duplicate name " + quote(name) + " (also at " + it->second + ")");
    return name;
  }

 private:
  std::map<std::string, std::string> seen_;  // name -> the path where it was first seen
};

Box box_value(const json& j, const std::string& path, NameRegistry& names) {
  expect_keys(j, path, {"name", "pose", "size"});
  Box b;
  b.name = names.check(j["name"], child_path(path, "name"));
  b.pose = pose_value(j["pose"], child_path(path, "pose"));
  const std::string sp = child_path(path, "size");
  const json& s = array_exact(j["size"], sp, 3);
  for (std::size_t i = 0; i < 3; ++i) b.size[int(i)] = size_component(s[i], index_path(sp, i));
  return b;
}

RobotPlacement robot_value(const json& j, const std::string& path, NameRegistry& names) {
  expect_keys(j, path, {"name", "model", "base", "mobile"});
  RobotPlacement r;
  r.name = names.check(j["name"], child_path(path, "name"));
  const std::string mp = child_path(path, "model");
  r.model = string_value(j["model"], mp);
  bool known = false;
  for (const char* m : kKnownModels) known = known || r.model == m;
  if (!known) fail(mp, "unknown robot model " + show_string(r.model) + " (known: panda)");
  r.base = pose_value(j["base"], child_path(path, "base"));
  r.mobile = bool_value(j["mobile"], child_path(path, "mobile"));
  return r;
}

GoalRegion goal_value(const json& j, const std::string& path) {
  expect_keys(j, path, {"pose", "size"});
  GoalRegion g;
  g.pose = pose_value(j["pose"], child_path(path, "pose"));
  const std::string sp = child_path(path, "size");
  const json& s = array_exact(j["size"], sp, 2);
  for (std::size_t i = 0; i < 2; ++i) g.size[i] = size_component(s[i], index_path(sp, i));
  return g;
}

std::string known_tasks_list() {
  std::string list;
  for (const char* t : kKnownTasks) list += std::string(list.empty() ? "" : ", ") + t;
  return list;
}

// Task rules, after every field has passed.
void check_task_rules(const Scene& s) {
  if (s.task == "pick-place") {
    if (s.robots.size() != 1) fail("robots", "pick-place needs exactly 1 robot, got " + std::to_string(s.robots.size()));
    if (s.robots[0].mobile) fail("robots[0].mobile", "pick-place needs a fixed robot (mobile: false)");
    if (s.objects.size() != 1) fail("objects", "pick-place needs exactly 1 object, got " + std::to_string(s.objects.size()));
    if (s.goals.size() != 1) fail("goals", "pick-place needs exactly 1 goal region, got " + std::to_string(s.goals.size()));
  }
  if (s.task == "assembly" || s.task == "handover") {
    const std::string& t = s.task;
    if (s.robots.size() != 2) fail("robots", t + " needs exactly 2 robots, got " + std::to_string(s.robots.size()));
    for (std::size_t i = 0; i < 2; ++i)
      if (!s.robots[i].mobile) fail(index_path("robots", i) + ".mobile", t + " needs mobile robots (mobile: true)");
    const std::size_t objects = t == "assembly" ? 2 : 1, goals = t == "assembly" ? 0 : 1;
    if (s.objects.size() != objects)
      fail("objects", t + " needs exactly " + std::to_string(objects) + " object" + (objects == 1 ? "" : "s") + ", got " +
                          std::to_string(s.objects.size()));
    if (s.goals.size() != goals)
      fail("goals", t + " needs exactly " + std::to_string(goals) + " goal region" + (goals == 1 ? "" : "s") + ", got " +
                        std::to_string(s.goals.size()));
  }
}

// A non-negative integer, however the parser stored it ("-0" is a signed integer 0).
bool non_negative_integer(const json& j, std::uint64_t& out) {
  if (j.is_number_unsigned()) {
    out = j.get<std::uint64_t>();
    return true;
  }
  if (j.is_number_integer() && j.get<std::int64_t>() >= 0) {
    out = std::uint64_t(j.get<std::int64_t>());
    return true;
  }
  return false;
}

void check_format(const json& root) {
  const std::string format = string_value(root["format"], "format");
  if (format != kFormat) fail("format", std::string("must be \"") + kFormat + "\", got " + show_string(format));
}

// The file's version: 1 (before difficulty presets; read, difficulty "none") or kFormatVersion.
int check_version(const json& root) {
  const json& v = root["version"];
  if (!v.is_number_integer()) fail("version", "must be an integer, got " + show_value(v));
  std::uint64_t version = 0;
  if (!non_negative_integer(v, version) || (version != 1 && version != std::uint64_t(Scene::kFormatVersion)))
    fail("version", "unsupported version " + show_value(v) + " (this build reads versions 1 and " +
                        std::to_string(Scene::kFormatVersion) + ")");
  return int(version);
}

// --- Geometry the tasks rely on (docs/scene-format.md, "Geometry").

struct Footprint {  // an upright box's (or goal region's) rectangle on the table top
  double cx, cy, hx, hy, c, s;  // centre, half sides, cos / sin of the yaw
  void corners(double out[4][2]) const {
    int k = 0;
    for (const double ex : {-hx, hx})
      for (const double ey : {-hy, hy}) {
        out[k][0] = cx + c * ex - s * ey;
        out[k][1] = cy + s * ex + c * ey;
        ++k;
      }
  }
};

Footprint footprint_of(const PoseWxyz& pose, double sx, double sy) {
  const Mat3d R = pose.to_pose().R;
  const double n = std::sqrt(R.m[0][0] * R.m[0][0] + R.m[1][0] * R.m[1][0]);
  const double c = n > 0 ? R.m[0][0] / n : 1.0, s = n > 0 ? R.m[1][0] / n : 0.0;
  return {pose.position.x, pose.position.y, sx / 2, sy / 2, c, s};
}

// Penetration depth of two rectangles along their separating-axis candidates (<= 0: apart or
// touching).
double overlap_depth(const Footprint& a, const Footprint& b) {
  double ca[4][2], cb[4][2];
  a.corners(ca);
  b.corners(cb);
  double depth = 1e300;
  const double axes[4][2] = {{a.c, a.s}, {-a.s, a.c}, {b.c, b.s}, {-b.s, b.c}};
  for (const auto& ax : axes) {
    double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
    for (int k = 0; k < 4; ++k) {
      const double pa = ca[k][0] * ax[0] + ca[k][1] * ax[1], pb = cb[k][0] * ax[0] + cb[k][1] * ax[1];
      amin = std::min(amin, pa), amax = std::max(amax, pa), bmin = std::min(bmin, pb), bmax = std::max(bmax, pb);
    }
    depth = std::min(depth, std::min(amax - bmin, bmax - amin));
  }
  return depth;
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

bool upright(const PoseWxyz& pose) { return pose.to_pose().R.m[2][2] >= 1 - kUprightTol; }

// Distance of a point to the table's rectangle (0 inside) and to its boundary.
double outside_distance(double x, double y, double tx, double ty) {
  const double dx = std::max(0.0, std::fabs(x) - tx), dy = std::max(0.0, std::fabs(y) - ty);
  return std::sqrt(dx * dx + dy * dy);
}
double edge_distance(double x, double y, double tx, double ty) {
  const double out = outside_distance(x, y, tx, ty);
  return out > 0 ? out : std::min(tx - std::fabs(x), ty - std::fabs(y));
}

void check_on_table(const Footprint& f, double tx, double ty, const std::string& path, const char* what) {
  double c[4][2];
  f.corners(c);
  for (const auto& p : c)
    if (!(std::fabs(p[0]) <= tx + kGeomTol && std::fabs(p[1]) <= ty + kGeomTol))
      fail(path, std::string(what) + " must lie on the table top (x in [" + num(-tx) + ", " + num(tx) + "], y in [" +
                     num(-ty) + ", " + num(ty) + "]); its corner (" + num(p[0]) + ", " + num(p[1]) + ") does not");
}

void check_resting_box(const Box& b, const std::string& path, double tx, double ty) {
  if (!upright(b.pose))
    fail(path + ".pose.quat_wxyz", "must turn the box about the vertical only (it rests upright on the table top)");
  const double bottom = b.pose.position.z - b.size.z / 2;
  if (!(std::fabs(bottom) <= kGeomTol))
    fail(path + ".pose.position[2]", "must be size[2] / 2 = " + num(b.size.z / 2) +
                                         " (the box rests on the table top, z = 0), got " + num(b.pose.position.z));
  check_on_table(footprint_of(b.pose, b.size.x, b.size.y), tx, ty, path + ".pose", "its footprint");
}

void check_geometry(const Scene& s) {
  const Box& t = s.table;
  if (!(std::fabs(t.pose.position.x) <= kGeomTol && std::fabs(t.pose.position.y) <= kGeomTol))
    fail("table.pose.position", "the table must be centred at the origin in x and y (the tasks' models assume it), got (" +
                                    num(t.pose.position.x) + ", " + num(t.pose.position.y) + ")");
  {
    const Mat3d R = t.pose.to_pose().R;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        if (!(std::fabs(R.m[i][j] - (i == j ? 1.0 : 0.0)) <= kUprightTol))
          fail("table.pose.quat_wxyz", "must be the identity (the table may not be rotated)");
  }
  if (!(std::fabs(t.pose.position.z + t.size.z / 2) <= kGeomTol))
    fail("table.pose.position[2]", "must be -size[2] / 2 = " + num(-t.size.z / 2) + " (the table top at z = 0), got " +
                                       num(t.pose.position.z));
  const double tx = t.size.x / 2, ty = t.size.y / 2;
  for (std::size_t i = 0; i < s.obstacles.size(); ++i) check_resting_box(s.obstacles[i], index_path("obstacles", i), tx, ty);
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    const std::string path = index_path("objects", i);
    check_resting_box(s.objects[i], path, tx, ty);
    const Footprint f = footprint_of(s.objects[i].pose, s.objects[i].size.x, s.objects[i].size.y);
    for (std::size_t k = 0; k < s.obstacles.size(); ++k) {
      const Box& o = s.obstacles[k];
      const double d = overlap_depth(f, footprint_of(o.pose, o.size.x, o.size.y));
      if (d > kGeomTol)
        fail(path + ".pose", "inside " + index_path("obstacles", k) + " ('" + o.name + "'): the footprints overlap by " +
                                 num(d) + " m");
    }
    for (std::size_t k = 0; k < i; ++k) {
      const Box& o = s.objects[k];
      const double d = overlap_depth(f, footprint_of(o.pose, o.size.x, o.size.y));
      if (d > kGeomTol)
        fail(path + ".pose", "inside " + index_path("objects", k) + " ('" + o.name + "'): the footprints overlap by " +
                                 num(d) + " m");
    }
  }
  for (std::size_t i = 0; i < s.goals.size(); ++i) {
    const std::string path = index_path("goals", i);
    const GoalRegion& g = s.goals[i];
    if (!upright(g.pose)) fail(path + ".pose.quat_wxyz", "must turn the region about the vertical only (it lies on the table top)");
    if (!(std::fabs(g.pose.position.z) <= kGeomTol))
      fail(path + ".pose.position[2]", "must be 0 (the goal region lies on the table top), got " + num(g.pose.position.z));
    check_on_table(footprint_of(g.pose, g.size[0], g.size[1]), tx, ty, path + ".pose", "the region");
  }
  for (std::size_t i = 0; i < s.robots.size(); ++i) {
    const std::string path = index_path("robots", i) + ".base";
    const RobotPlacement& r = s.robots[i];
    if (!upright(r.base)) fail(path + ".quat_wxyz", "must turn the base about the vertical only");
    // a mobile base's link0 is at the table top's height (the bases' rows assume it); a fixed
    // robot may stand on a pedestal, at any height
    if (r.mobile && !(std::fabs(r.base.position.z) <= kGeomTol))
      fail(path + ".position[2]", "must be 0 for a mobile robot (link0 at the table top's height), got " + num(r.base.position.z));
    const double x = r.base.position.x, y = r.base.position.y;
    if (r.mobile) {
      const double out = outside_distance(x, y, tx, ty);
      if (!(out >= kMobileBaseRadius - kGeomTol && out <= kMobileBaseMaxEdge + kGeomTol))
        fail(path + ".position", "a mobile robot's nominal base must stand at the table's edge: link0 " + num(kMobileBaseRadius) +
                                     " .. " + num(kMobileBaseMaxEdge) + " m outside the table top (its disc clear of the table), it is " +
                                     num(out) + " m outside");
    } else if (!(edge_distance(x, y, tx, ty) <= kFixedBaseEdge + kGeomTol)) {
      fail(path + ".position", "a fixed robot must stand at the table's edge: link0 within " + num(kFixedBaseEdge) +
                                   " m of it, it is " + num(edge_distance(x, y, tx, ty)) + " m away");
    }
  }
}

Scene scene_value(const json& root) {
  // format and version first: a file of another kind or version is refused as such, not for
  // the keys it has or lacks.
  if (!root.is_object()) fail("", std::string("must be an object, got ") + show_value(root));
  if (root.contains("format")) check_format(root);
  const int version = root.contains("version") ? check_version(root) : Scene::kFormatVersion;
  if (version == 1)
    expect_keys(root, "", {"format", "version", "task", "seed", "units", "table", "robots", "obstacles", "objects", "goals"});
  else
    expect_keys(root, "",
                {"format", "version", "task", "seed", "difficulty", "units", "table", "robots", "obstacles", "objects", "goals"});
  Scene s;
  s.version = Scene::kFormatVersion;  // a version-1 file is read as version 2 with difficulty "none"

  s.task = string_value(root["task"], "task");
  bool known = false;
  for (const char* t : kKnownTasks) known = known || s.task == t;
  if (!known) fail("task", "unknown task " + show_string(s.task) + " (known: " + known_tasks_list() + ")");

  if (!non_negative_integer(root["seed"], s.seed))
    fail("seed", "must be a non-negative integer, got " + show_value(root["seed"]));
  if (version != 1) {
    s.difficulty = string_value(root["difficulty"], "difficulty");
    bool known_d = false;
    for (const char* d : kKnownDifficulties) known_d = known_d || s.difficulty == d;
    if (!known_d) fail("difficulty", "unknown difficulty " + show_string(s.difficulty) + " (known: easy, hard, none)");
  }

  const std::string units = string_value(root["units"], "units");
  if (units != kUnits) fail("units", std::string("must be \"") + kUnits + "\", got " + show_string(units));

  NameRegistry names;
  s.table = box_value(root["table"], "table", names);
  {
    const json& a = array_of(root["robots"], "robots", kMaxEntries);
    for (std::size_t i = 0; i < a.size(); ++i) s.robots.push_back(robot_value(a[i], index_path("robots", i), names));
  }
  {
    const json& a = array_of(root["obstacles"], "obstacles", kMaxEntries);
    for (std::size_t i = 0; i < a.size(); ++i) s.obstacles.push_back(box_value(a[i], index_path("obstacles", i), names));
  }
  {
    const json& a = array_of(root["objects"], "objects", kMaxEntries);
    for (std::size_t i = 0; i < a.size(); ++i) s.objects.push_back(box_value(a[i], index_path("objects", i), names));
  }
  {
    const json& a = array_of(root["goals"], "goals", kMaxEntries);
    for (std::size_t i = 0; i < a.size(); ++i) s.goals.push_back(goal_value(a[i], index_path("goals", i)));
  }
  check_task_rules(s);
  check_geometry(s);
  return s;
}

// ---- writing ----------------------------------------------------------------------------------

class Writer {
 public:
  std::string out;

  void number(double v, const std::string& path) {
    if (!std::isfinite(v)) throw Error(path + ": cannot write a non-finite number (" + show_number(v) + ")");
    out += format_double(v);
  }
  void numbers(const double* v, int n, const std::string& path) {
    out += '[';
    for (int i = 0; i < n; ++i) {
      if (i) out += ", ";
      number(v[i], index_path(path, std::size_t(i)));
    }
    out += ']';
  }
  void pose(const PoseWxyz& p, const std::string& path) {
    const double pos[3] = {p.position.x, p.position.y, p.position.z};
    const double q[4] = {p.quat_wxyz.w, p.quat_wxyz.x, p.quat_wxyz.y, p.quat_wxyz.z};
    out += "{\"position\": ";
    numbers(pos, 3, child_path(path, "position"));
    out += ", \"quat_wxyz\": ";
    numbers(q, 4, child_path(path, "quat_wxyz"));
    out += '}';
  }
  // A box as a block at `indent` spaces.
  void box(const Box& b, const std::string& path, const std::string& indent) {
    const double size[3] = {b.size.x, b.size.y, b.size.z};
    out += "{\n" + indent + "  \"name\": " + quote(b.name) + ",\n" + indent + "  \"pose\": ";
    pose(b.pose, child_path(path, "pose"));
    out += ",\n" + indent + "  \"size\": ";
    numbers(size, 3, child_path(path, "size"));
    out += "\n" + indent + "}";
  }
  void robot(const RobotPlacement& r, const std::string& path, const std::string& indent) {
    out += "{\n" + indent + "  \"name\": " + quote(r.name) + ",\n" + indent + "  \"model\": " + quote(r.model) + ",\n" +
           indent + "  \"base\": ";
    pose(r.base, child_path(path, "base"));
    out += ",\n" + indent + "  \"mobile\": " + (r.mobile ? "true" : "false") + "\n" + indent + "}";
  }
  void goal(const GoalRegion& g, const std::string& path, const std::string& indent) {
    out += "{\n" + indent + "  \"pose\": ";
    pose(g.pose, child_path(path, "pose"));
    out += ",\n" + indent + "  \"size\": ";
    numbers(g.size.data(), 2, child_path(path, "size"));
    out += "\n" + indent + "}";
  }
  template <class T, class F>
  void list(const char* key, const std::vector<T>& items, F&& write_one, bool last) {
    out += std::string("  \"") + key + "\": [";
    for (std::size_t i = 0; i < items.size(); ++i) {
      out += i ? ",\n    " : "\n    ";
      write_one(items[i], index_path(key, i), std::string("    "));
    }
    out += items.empty() ? "]" : "\n  ]";
    out += last ? "\n" : ",\n";
  }
};

}  // namespace

Scene parse_scene_json(const std::string& text) {
  const json root = parse_tree(text);
  return scene_value(root);
}

std::string scene_to_json(const Scene& scene) {
  Writer w;
  w.out += "{\n";
  w.out += std::string("  \"format\": \"") + kFormat + "\",\n";
  w.out += "  \"version\": " + std::to_string(Scene::kFormatVersion) + ",\n";
  w.out += "  \"task\": " + quote(scene.task) + ",\n";
  w.out += "  \"seed\": " + std::to_string(scene.seed) + ",\n";
  w.out += "  \"difficulty\": " + quote(scene.difficulty) + ",\n";
  w.out += std::string("  \"units\": \"") + kUnits + "\",\n";
  w.out += "  \"table\": ";
  w.box(scene.table, "table", "  ");
  w.out += ",\n";
  w.list("robots", scene.robots, [&](const RobotPlacement& r, const std::string& p, const std::string& in) { w.robot(r, p, in); }, false);
  w.list("obstacles", scene.obstacles, [&](const Box& b, const std::string& p, const std::string& in) { w.box(b, p, in); }, false);
  w.list("objects", scene.objects, [&](const Box& b, const std::string& p, const std::string& in) { w.box(b, p, in); }, false);
  w.list("goals", scene.goals, [&](const GoalRegion& g, const std::string& p, const std::string& in) { w.goal(g, p, in); }, true);
  w.out += "}\n";
  return std::move(w.out);
}

Scene load_scene(const std::string& path) {
  const std::string text = read_file(path);
  try {
    return parse_scene_json(text);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
}

void save_scene(const std::string& path, const Scene& scene) {
  std::string text;
  try {
    text = scene_to_json(scene);
    (void)parse_scene_json(text);  // never write a file that load_scene would refuse
  } catch (const Error& e) {
    throw Error("cannot save '" + path + "': invalid scene: " + e.what());
  }
  write_file_atomic(path, text);
}

}  // namespace dgcs
