// The scene file format: exact round trips, and a table of malformed files, each refused with a
// message that starts with the path of the offending field (docs/scene-format.md).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/scenes/assembly_sampler.h"
#include "dgcs/scenes/handover_sampler.h"
#include "dgcs/scenes/pick_place_sampler.h"

namespace {

using dgcs::Scene;
using ojson = nlohmann::ordered_json;

std::uint64_t bits(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

// Bit-for-bit equality of two scenes (doubles compared by their bits: -0.0 != 0.0).
void expect_identical(const Scene& a, const Scene& b) {
  auto same_d = [](double x, double y, const std::string& what) {
    EXPECT_EQ(bits(x), bits(y)) << what << ": " << x << " vs " << y;
  };
  auto same_pose = [&](const dgcs::PoseWxyz& x, const dgcs::PoseWxyz& y, const std::string& what) {
    for (int i = 0; i < 3; ++i) same_d(x.position[i], y.position[i], what + ".position");
    same_d(x.quat_wxyz.w, y.quat_wxyz.w, what + ".w");
    same_d(x.quat_wxyz.x, y.quat_wxyz.x, what + ".x");
    same_d(x.quat_wxyz.y, y.quat_wxyz.y, what + ".y");
    same_d(x.quat_wxyz.z, y.quat_wxyz.z, what + ".z");
  };
  auto same_box = [&](const dgcs::Box& x, const dgcs::Box& y, const std::string& what) {
    EXPECT_EQ(x.name, y.name) << what;
    same_pose(x.pose, y.pose, what + ".pose");
    for (int i = 0; i < 3; ++i) same_d(x.size[i], y.size[i], what + ".size");
  };
  EXPECT_EQ(a.version, b.version);
  EXPECT_EQ(a.task, b.task);
  EXPECT_EQ(a.seed, b.seed);
  same_box(a.table, b.table, "table");
  ASSERT_EQ(a.robots.size(), b.robots.size());
  for (size_t i = 0; i < a.robots.size(); ++i) {
    EXPECT_EQ(a.robots[i].name, b.robots[i].name);
    EXPECT_EQ(a.robots[i].model, b.robots[i].model);
    EXPECT_EQ(a.robots[i].mobile, b.robots[i].mobile);
    same_pose(a.robots[i].base, b.robots[i].base, "robots.base");
  }
  ASSERT_EQ(a.obstacles.size(), b.obstacles.size());
  for (size_t i = 0; i < a.obstacles.size(); ++i) same_box(a.obstacles[i], b.obstacles[i], "obstacles");
  ASSERT_EQ(a.objects.size(), b.objects.size());
  for (size_t i = 0; i < a.objects.size(); ++i) same_box(a.objects[i], b.objects[i], "objects");
  ASSERT_EQ(a.goals.size(), b.goals.size());
  for (size_t i = 0; i < a.goals.size(); ++i) {
    same_pose(a.goals[i].pose, b.goals[i].pose, "goals.pose");
    same_d(a.goals[i].size[0], b.goals[i].size[0], "goals.size");
    same_d(a.goals[i].size[1], b.goals[i].size[1], "goals.size");
  }
}

// The message of the dgcs::Error that parsing `text` throws ("" when it does not throw, and
// "<other exception>" for anything but a dgcs::Error).
std::string refusal(const std::string& text) {
  try {
    (void)dgcs::parse_scene_json(text);
  } catch (const dgcs::Error& e) {
    return e.what();
  } catch (...) {
    return "<other exception>";
  }
  return "";
}

ojson sampled_doc(std::uint64_t seed = 7) { return ojson::parse(dgcs::scene_to_json(dgcs::sample_pick_place_scene(seed))); }

// A file name of this process only (tests may run in parallel processes, ctest -j).
// They are removed when the test program ends.
struct TempFiles {
  std::vector<std::string> paths;
  ~TempFiles() {
    for (const auto& p : paths) std::remove(p.c_str());
  }
};
std::string temp_path(const std::string& name) {
  static TempFiles files;
  const std::string p = ::testing::TempDir() + "dgcs_scene_json_" + std::to_string(::getpid()) + "_" + name;
  if (std::find(files.paths.begin(), files.paths.end(), p) == files.paths.end()) files.paths.push_back(p);
  return p;
}

TEST(SceneJson, RoundTripIsBitExactForSampledScenes) {
  for (std::uint64_t seed = 0; seed < 64; ++seed) {
    const Scene s = dgcs::sample_pick_place_scene(seed);
    const std::string text = dgcs::scene_to_json(s);
    const Scene back = dgcs::parse_scene_json(text);
    expect_identical(s, back);
    EXPECT_EQ(dgcs::scene_to_json(back), text) << "seed " << seed;
  }
}

TEST(SceneJson, RoundTripIsBitExactForAwkwardNumbers) {
  // awkward numbers where the geometry rules (docs/scene-format.md, "Geometry") still hold
  Scene s = dgcs::sample_pick_place_scene(3);
  s.seed = std::numeric_limits<std::uint64_t>::max();
  s.table.size.z = 1.0 / 3.0;
  s.table.pose.position = {-0.0, 0.0, -s.table.size.z / 2};
  const double ang = 2.0 / 3.0;
  s.objects[0].pose.quat_wxyz = {std::cos(ang), 0.0, -0.0, std::sin(ang)};
  s.objects[0].size = {0.03, 1e-5, std::nextafter(0.1, 0.0)};
  s.objects[0].pose.position.z = s.objects[0].size.z / 2;
  s.goals[0].size = {0.1 + 0.2, 5e-324};
  const std::string text = dgcs::scene_to_json(s);
  const Scene back = dgcs::parse_scene_json(text);
  expect_identical(s, back);
  EXPECT_EQ(dgcs::scene_to_json(back), text);
  EXPECT_NE(text.find("-0.0"), std::string::npos) << "a negative zero keeps its sign";
  EXPECT_NE(text.find("18446744073709551615"), std::string::npos);
  EXPECT_NE(text.find("5e-324"), std::string::npos);
}

TEST(SceneJson, VersionOneIsReadWithDifficultyNone) {
  ojson j = sampled_doc();
  j["version"] = 1;
  j.erase("difficulty");
  const Scene s = dgcs::parse_scene_json(j.dump());
  EXPECT_EQ(s.difficulty, "none");
  EXPECT_EQ(s.version, 2);
  const std::string text = dgcs::scene_to_json(s);
  EXPECT_NE(text.find("\"version\": 2,"), std::string::npos);
  EXPECT_NE(text.find("\"difficulty\": \"none\","), std::string::npos);
  // a version-1 file with the version-2 key is refused as an unknown key
  j["difficulty"] = "easy";
  EXPECT_EQ(refusal(j.dump()).rfind("difficulty: unknown key", 0), 0u) << refusal(j.dump());
}

TEST(SceneJson, KeysComeInTheDocumentedOrder) {
  const std::string text = dgcs::scene_to_json(dgcs::sample_pick_place_scene(1));
  size_t at = 0;
  for (const char* key : {"\"format\"", "\"version\"", "\"task\"", "\"seed\"", "\"difficulty\"", "\"units\"", "\"table\"", "\"robots\"",
                          "\"obstacles\"", "\"objects\"", "\"goals\""}) {
    const size_t p = text.find(key, at);
    ASSERT_NE(p, std::string::npos) << key;
    at = p;
  }
  EXPECT_EQ(text.rfind("{\n  \"format\": \"dgcs-scene\",\n  \"version\": 2,\n  \"task\": \"pick-place\",\n", 0), 0u);
  EXPECT_NE(text.find("\"units\": \"m, rad\""), std::string::npos);
}

TEST(SceneJson, AcceptsAnyWhitespaceAndKeyOrder) {
  ojson j = sampled_doc();
  // Reverse the top-level key order and print compactly: the same scene.
  ojson r = ojson::object();
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  for (auto k = keys.rbegin(); k != keys.rend(); ++k) r[*k] = j[*k];
  expect_identical(dgcs::parse_scene_json(r.dump()), dgcs::parse_scene_json(j.dump(4)));
}

TEST(SceneJson, QuaternionNormToleranceIs1e6) {
  ojson j = sampled_doc();
  j["objects"][0]["pose"]["quat_wxyz"] = {1.0 + 5e-7, 0.0, 0.0, 0.0};
  EXPECT_EQ(refusal(j.dump()), "");  // accepted as written, not normalized
  EXPECT_EQ(dgcs::parse_scene_json(j.dump()).objects[0].pose.quat_wxyz.w, 1.0 + 5e-7);
  j["objects"][0]["pose"]["quat_wxyz"] = {1.0 + 2e-6, 0.0, 0.0, 0.0};
  EXPECT_EQ(refusal(j.dump()).rfind("objects[0].pose.quat_wxyz: must be a unit quaternion", 0), 0u) << refusal(j.dump());
}

TEST(SceneJson, MinusZeroIsANonNegativeInteger) {
  std::string t = dgcs::scene_to_json(dgcs::sample_pick_place_scene(1));
  t.replace(t.find("\"seed\": 1"), 9, "\"seed\": -0");
  EXPECT_EQ(dgcs::parse_scene_json(t).seed, 0u);
}

TEST(SceneJson, TwoRobotTasksHaveTheirRules) {
  // a valid two-robot scene of each task, then each rule broken in turn
  for (const char* task : {"assembly", "handover"}) {
    const bool assembly = std::string(task) == "assembly";
    ojson j = ojson::parse(dgcs::scene_to_json(assembly ? dgcs::sample_assembly_scene(7) : dgcs::sample_handover_scene(7)));
    const Scene s = dgcs::parse_scene_json(j.dump());
    EXPECT_EQ(s.task, task);
    EXPECT_EQ(s.robots.size(), 2u);
    ojson k = j;
    k["robots"][1]["mobile"] = false;
    EXPECT_EQ(refusal(k.dump()).rfind("robots[1].mobile: " + std::string(task) + " needs mobile robots", 0), 0u)
        << refusal(k.dump());
    k = j;
    k["robots"].erase(1);
    EXPECT_EQ(refusal(k.dump()).rfind("robots: " + std::string(task) + " needs exactly 2 robots, got 1", 0), 0u)
        << refusal(k.dump());
    k = j;
    k["objects"].erase(0);
    EXPECT_EQ(refusal(k.dump()).rfind("objects: " + std::string(task) + " needs exactly", 0), 0u) << refusal(k.dump());
    k = j;
    k["goals"] = assembly ? sampled_doc()["goals"] : ojson::array();
    EXPECT_EQ(refusal(k.dump()).rfind("goals: " + std::string(task) + " needs exactly " + (assembly ? "0" : "1"), 0), 0u)
        << refusal(k.dump());
    // geometry: a nominal base on the table, or far from it; two objects in one place
    k = j;
    k["robots"][0]["base"]["position"] = {0.0, 0.0, 0.0};
    EXPECT_EQ(refusal(k.dump()).rfind("robots[0].base.position: a mobile robot's nominal base must stand at the table's edge", 0), 0u)
        << refusal(k.dump());
    k = j;
    k["robots"][0]["base"]["position"][2] = 0.1;
    EXPECT_EQ(refusal(k.dump()).rfind("robots[0].base.position[2]: must be 0 for a mobile robot", 0), 0u) << refusal(k.dump());
    k = j;
    k["robots"][1]["base"]["position"] = {2.0, 0.0, 0.0};
    EXPECT_EQ(refusal(k.dump()).rfind("robots[1].base.position: a mobile robot's nominal base must stand at the table's edge", 0), 0u)
        << refusal(k.dump());
    if (assembly) {
      k = j;
      k["objects"][1]["pose"] = k["objects"][0]["pose"];
      k["objects"][1]["size"] = k["objects"][0]["size"];
      EXPECT_EQ(refusal(k.dump()).rfind("objects[1].pose: inside objects[0] ('object_1')", 0), 0u) << refusal(k.dump());
    }
  }
}

struct Malformed {
  const char* name;
  std::function<std::string()> text;  // the malformed file
  const char* expected_prefix;        // the message must start with this (the field's path first)
  const char* expected_part = "";     // and contain this
};

std::string with(const std::function<void(ojson&)>& edit) {
  ojson j = sampled_doc();
  edit(j);
  return j.dump(2);
}

// Replaces the first occurrence of a sentinel number in the text by `raw` (for numbers that
// JSON libraries cannot write: 1e999, NaN, huge integers).
std::string with_raw_number(const std::function<void(ojson&)>& put_sentinel, const std::string& raw) {
  std::string t = with(put_sentinel);
  const std::string sentinel = "4242.4242";
  const size_t p = t.find(sentinel);
  if (p == std::string::npos) return "sentinel not found";
  return t.replace(p, sentinel.size(), raw);
}

const std::vector<Malformed>& malformed_cases() {
  static const std::vector<Malformed> cases = {
      // missing keys
      {"missing top-level key", [] { return with([](ojson& j) { j.erase("seed"); }); }, "seed: missing"},
      {"missing nested key", [] { return with([](ojson& j) { j["obstacles"][1].erase("size"); }); },
       "obstacles[1].size: missing"},
      {"missing pose part", [] { return with([](ojson& j) { j["robots"][0]["base"].erase("quat_wxyz"); }); },
       "robots[0].base.quat_wxyz: missing"},
      // unknown keys
      {"unknown top-level key (typo)", [] { return with([](ojson& j) { j["obstacle"] = ojson::array(); }); },
       "obstacle: unknown key", "expected: format, version"},
      {"unknown nested key", [] { return with([](ojson& j) { j["objects"][0]["colour"] = "red"; }); },
       "objects[0].colour: unknown key", "expected: name, pose, size"},
      {"unknown key that is not an identifier", [] { return with([](ojson& j) { j["goals"][0]["a b"] = 1; }); },
       "goals[0][\"a b\"]: unknown key"},
      // wrong types
      {"string for a number", [] { return with([](ojson& j) { j["obstacles"][0]["size"][1] = "0.1"; }); },
       "obstacles[0].size[1]: must be a number, got \"0.1\""},
      {"number for a bool", [] { return with([](ojson& j) { j["robots"][0]["mobile"] = 0; }); },
       "robots[0].mobile: must be true or false, got 0"},
      {"array for an object", [] { return with([](ojson& j) { j["table"] = ojson::array(); }); },
       "table: must be an object, got an array"},
      {"object for an array", [] { return with([](ojson& j) { j["obstacles"] = ojson::object(); }); },
       "obstacles: must be an array, got an object"},
      {"null for a pose", [] { return with([](ojson& j) { j["goals"][0]["pose"] = nullptr; }); },
       "goals[0].pose: must be an object, got null"},
      {"number for a name", [] { return with([](ojson& j) { j["obstacles"][2]["name"] = 3; }); },
       "obstacles[2].name: must be a string, got 3"},
      {"fractional seed", [] { return with([](ojson& j) { j["seed"] = 1.5; }); },
       "seed: must be a non-negative integer, got 1.5"},
      {"float seed", [] { return with([](ojson& j) { j["seed"] = 2.0; }); },
       "seed: must be a non-negative integer, got 2.0"},
      {"negative seed", [] { return with([](ojson& j) { j["seed"] = -3; }); },
       "seed: must be a non-negative integer, got -3"},
      {"seed beyond 64 bits",
       [] { return with_raw_number([](ojson& j) { j["seed"] = 4242.4242; }, "18446744073709551616"); },
       "seed: must be a non-negative integer, got 18446744073709551616.0"},
      {"float version", [] { return with([](ojson& j) { j["version"] = 1.0; }); }, "version: must be an integer"},
      // format, version, units
      {"other format", [] { return with([](ojson& j) { j["format"] = "dgcs-dataset"; }); },
       "format: must be \"dgcs-scene\", got \"dgcs-dataset\""},
      {"future version", [] { return with([](ojson& j) { j["version"] = 3; }); },
       "version: unsupported version 3 (this build reads versions 1 and 2)"},
      {"future version with new keys",
       [] {
         return with([](ojson& j) {
           j["version"] = 3;
           j["lights"] = ojson::array();
         });
       },
       "version: unsupported version 3"},
      {"another file format", [] { return std::string(R"({"format": "dgcs-samples", "x": [1, 2]})"); },
       "format: must be \"dgcs-scene\", got \"dgcs-samples\""},
      {"other units", [] { return with([](ojson& j) { j["units"] = "mm, deg"; }); }, "units: must be \"m, rad\""},
      // non-finite and huge numbers
      {"number overflowing a double",
       [] { return with_raw_number([](ojson& j) { j["objects"][0]["size"][0] = 4242.4242; }, "1e999"); },
       "objects[0].size[0]: number \"1e999\" is not finite"},
      {"negative overflow in a position",
       [] { return with_raw_number([](ojson& j) { j["obstacles"][1]["pose"]["position"][2] = 4242.4242; }, "-2e308"); },
       "obstacles[1].pose.position[2]: number \"-2e308\" is not finite"},
      {"NaN literal", [] { return with_raw_number([](ojson& j) { j["objects"][0]["size"][0] = 4242.4242; }, "NaN"); },
       "JSON syntax error at byte"},
      {"huge integer position",
       [] {
         return with_raw_number([](ojson& j) { j["obstacles"][0]["pose"]["position"][0] = 4242.4242; },
                                "123456789012345678901234567890");
       },
       "obstacles[0].pose.position[0]: must be within [-100, 100] m, got 1.2345678901234568e+29"},
      {"position out of range", [] { return with([](ojson& j) { j["goals"][0]["pose"]["position"][1] = -100.5; }); },
       "goals[0].pose.position[1]: must be within [-100, 100] m, got -100.5"},
      // sizes
      {"negative size", [] { return with([](ojson& j) { j["obstacles"][2]["size"][1] = -0.1; }); },
       "obstacles[2].size[1]: must be > 0, got -0.1"},
      {"zero size", [] { return with([](ojson& j) { j["table"]["size"][2] = 0; }); }, "table.size[2]: must be > 0, got 0"},
      {"negative zero size", [] { return with([](ojson& j) { j["objects"][0]["size"][2] = -0.0; }); },
       "objects[0].size[2]: must be > 0, got -0"},
      {"oversized", [] { return with([](ojson& j) { j["goals"][0]["size"][0] = 25; }); },
       "goals[0].size[0]: must be <= 20 m, got 25"},
      // array lengths
      {"goal size of one side", [] { return with([](ojson& j) { j["goals"][0]["size"] = {0.1}; }); },
       "goals[0].size: must have exactly 2 elements, got 1"},
      {"box size of four", [] { return with([](ojson& j) { j["objects"][0]["size"].push_back(0.1); }); },
       "objects[0].size: must have exactly 3 elements, got 4"},
      {"position of two", [] { return with([](ojson& j) { j["robots"][0]["base"]["position"].erase(2); }); },
       "robots[0].base.position: must have exactly 3 elements, got 2"},
      {"quaternion of three", [] { return with([](ojson& j) { j["objects"][0]["pose"]["quat_wxyz"] = {1, 0, 0}; }); },
       "objects[0].pose.quat_wxyz: must have exactly 4 elements, got 3"},
      {"too many obstacles",
       [] {
         return with([](ojson& j) {
           const ojson o = j["obstacles"][0];
           j["obstacles"] = ojson::array();
           for (int i = 0; i < 65; ++i) {
             j["obstacles"].push_back(o);
             j["obstacles"].back()["name"] = "o" + std::to_string(i);
           }
         });
       },
       "obstacles: at most 64 entries, got 65"},
      // quaternions
      {"non-unit quaternion", [] { return with([](ojson& j) { j["objects"][0]["pose"]["quat_wxyz"] = {1, 0, 0, 0.01}; }); },
       "objects[0].pose.quat_wxyz: must be a unit quaternion (norm within 1e-6 of 1), got norm 1.0000499987500624"},
      {"zero quaternion", [] { return with([](ojson& j) { j["table"]["pose"]["quat_wxyz"] = {0, 0, 0, 0}; }); },
       "table.pose.quat_wxyz: must be a unit quaternion"},
      {"quaternion whose norm overflows",
       [] { return with([](ojson& j) { j["goals"][0]["pose"]["quat_wxyz"] = {1e200, 0, 0, 0}; }); },
       "goals[0].pose.quat_wxyz: must be a unit quaternion (norm within 1e-6 of 1), got norm inf"},
      // names
      {"duplicate name", [] { return with([](ojson& j) { j["obstacles"][2]["name"] = "obstacle_0"; }); },
       "obstacles[2].name: duplicate name \"obstacle_0\" (also at obstacles[0].name)"},
      {"duplicate name across kinds", [] { return with([](ojson& j) { j["table"]["name"] = "panda"; }); },
       "robots[0].name: duplicate name \"panda\" (also at table.name)"},
      {"empty name", [] { return with([](ojson& j) { j["objects"][0]["name"] = ""; }); },
       "objects[0].name: must not be empty"},
      {"name with a newline", [] { return with([](ojson& j) { j["objects"][0]["name"] = "a\nb"; }); },
       "objects[0].name: must consist of letters, digits"},
      // tasks
      {"unknown task", [] { return with([](ojson& j) { j["task"] = "pick_place"; }); },
       "task: unknown task \"pick_place\" (known: pick-place, assembly, handover)"},
      {"unknown robot model", [] { return with([](ojson& j) { j["robots"][0]["model"] = "ur5"; }); },
       "robots[0].model: unknown robot model \"ur5\" (known: panda)"},
      {"pick-place with two objects",
       [] {
         return with([](ojson& j) {
           j["objects"].push_back(j["objects"][0]);
           j["objects"][1]["name"] = "object_2";
         });
       },
       "objects: pick-place needs exactly 1 object, got 2"},
      {"pick-place with a mobile robot", [] { return with([](ojson& j) { j["robots"][0]["mobile"] = true; }); },
       "robots[0].mobile: pick-place needs a fixed robot"},
      {"pick-place without a goal", [] { return with([](ojson& j) { j["goals"] = ojson::array(); }); },
       "goals: pick-place needs exactly 1 goal region, got 0"},
      {"pick-place without a robot", [] { return with([](ojson& j) { j["robots"] = ojson::array(); }); },
       "robots: pick-place needs exactly 1 robot, got 0"},
      // difficulty (version 2)
      {"unknown difficulty", [] { return with([](ojson& j) { j["difficulty"] = "paper"; }); },
       "difficulty: unknown difficulty \"paper\" (known: easy, hard, none)"},
      {"version 2 without difficulty", [] { return with([](ojson& j) { j.erase("difficulty"); }); }, "difficulty: missing"},
      // geometry the tasks rely on
      {"object inside an obstacle",
       [] {
         return with([](ojson& j) {
           j["objects"][0]["pose"]["position"][0] = j["obstacles"][2]["pose"]["position"][0];
           j["objects"][0]["pose"]["position"][1] = j["obstacles"][2]["pose"]["position"][1];
         });
       },
       "objects[0].pose: inside obstacles[2] ('obstacle_2')"},
      {"goal 5 m off the table", [] { return with([](ojson& j) { j["goals"][0]["pose"]["position"][0] = 5.0; }); },
       "goals[0].pose: the region must lie on the table top"},
      {"goal above the table top", [] { return with([](ojson& j) { j["goals"][0]["pose"]["position"][2] = 0.05; }); },
       "goals[0].pose.position[2]: must be 0"},
      {"tilted goal", [] { return with([](ojson& j) { j["goals"][0]["pose"]["quat_wxyz"] = {0.8, 0.6, 0, 0}; }); },
       "goals[0].pose.quat_wxyz: must turn the region about the vertical only"},
      {"floating object",
       [] { return with([](ojson& j) { j["objects"][0]["pose"]["position"][2] = j["objects"][0]["pose"]["position"][2].get<double>() + 0.1; }); },
       "objects[0].pose.position[2]: must be size[2] / 2"},
      {"tilted object", [] { return with([](ojson& j) { j["objects"][0]["pose"]["quat_wxyz"] = {0.8, 0.6, 0, 0}; }); },
       "objects[0].pose.quat_wxyz: must turn the box about the vertical only"},
      {"object off the table", [] { return with([](ojson& j) { j["objects"][0]["pose"]["position"][1] = 0.9; }); },
       "objects[0].pose: its footprint must lie on the table top"},
      {"floating obstacle", [] { return with([](ojson& j) { j["obstacles"][1]["pose"]["position"][2] = 0.5; }); },
       "obstacles[1].pose.position[2]: must be size[2] / 2"},
      {"obstacle beside the table", [] { return with([](ojson& j) { j["obstacles"][0]["pose"]["position"][0] = -0.6; }); },
       "obstacles[0].pose: its footprint must lie on the table top"},
      {"table off centre", [] { return with([](ojson& j) { j["table"]["pose"]["position"][1] = 0.2; }); },
       "table.pose.position: the table must be centred at the origin in x and y"},
      {"table top not at z = 0", [] { return with([](ojson& j) { j["table"]["pose"]["position"][2] = 0.0; }); },
       "table.pose.position[2]: must be -size[2] / 2 = -0.025"},
      {"rotated table", [] { return with([](ojson& j) { j["table"]["pose"]["quat_wxyz"] = {0.8, 0, 0, 0.6}; }); },
       "table.pose.quat_wxyz: must be the identity"},
      {"fixed robot in the middle of the table",
       [] { return with([](ojson& j) { j["robots"][0]["base"]["position"][0] = 0.0; }); },
       "robots[0].base.position: a fixed robot must stand at the table's edge"},
      {"tilted robot", [] { return with([](ojson& j) { j["robots"][0]["base"]["quat_wxyz"] = {0.8, 0.6, 0, 0}; }); },
       "robots[0].base.quat_wxyz: must turn the base about the vertical only"},
      // JSON text
      {"duplicate key",
       [] {
         std::string t = with([](ojson&) {});
         return t.replace(t.find("\"seed\""), 0, "\"seed\": 3, ");
       },
       "seed: duplicate key"},
      {"duplicate nested key",
       [] {
         std::string t = with([](ojson&) {});
         const size_t p = t.find("\"position\"", t.find("\"objects\""));
         return t.replace(p, 0, "\"position\": [0, 0, 0], ");
       },
       "objects[0].pose.position: duplicate key"},
      {"truncated file",
       [] {
         const std::string t = with([](ojson&) {});
         return t.substr(0, t.size() / 2);
       },
       "JSON syntax error at byte"},
      {"empty file", [] { return std::string(); }, "JSON syntax error at byte 1"},
      {"trailing text", [] { return with([](ojson&) {}) + " {}"; }, "JSON syntax error at byte"},
      {"comment", [] { return "// a scene\n" + with([](ojson&) {}); }, "JSON syntax error at byte 1"},
      {"not an object", [] { return std::string("[1, 2]"); }, "scene: must be an object, got an array"},
      {"deep nesting", [] { return std::string(200, '[') + std::string(200, ']'); },
       "[0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0]: nested deeper than 16 levels"},
      {"invalid UTF-8 in a string",
       [] {
         std::string t = with([](ojson& j) { j["task"] = "ABC"; });
         return t.replace(t.find("ABC"), 3, "\xff\xfe");
       },
       "JSON syntax error at byte", "UTF-8"},
  };
  return cases;
}

TEST(SceneJson, MalformedInputsAreRefusedNamingTheField) {
  for (const Malformed& c : malformed_cases()) {
    const std::string text = c.text();
    const std::string message = refusal(text);
    EXPECT_EQ(message.rfind(c.expected_prefix, 0), 0u)
        << c.name << ":\n  expected a message starting with: " << c.expected_prefix << "\n  got: " << message;
    EXPECT_NE(message.find(c.expected_part), std::string::npos)
        << c.name << ":\n  expected a message containing: " << c.expected_part << "\n  got: " << message;
  }
}

TEST(SceneJson, SyntaxErrorsGiveTheBytePosition) {
  EXPECT_EQ(refusal("{\"format\": \"dgcs-scene\",, }").rfind("JSON syntax error at byte 25 (line 1, column 25):", 0), 0u)
      << refusal("{\"format\": \"dgcs-scene\",, }");
  const std::string t = dgcs::scene_to_json(dgcs::sample_pick_place_scene(2));
  const std::string cut = t.substr(0, 300);
  EXPECT_EQ(refusal(cut).rfind("JSON syntax error at byte 301 (", 0), 0u) << refusal(cut);
}

TEST(SceneJson, EveryTruncationIsRefusedWithADgcsError) {
  const std::string t = dgcs::scene_to_json(dgcs::sample_pick_place_scene(4));
  const size_t last_brace = t.rfind('}');
  for (size_t n = 0; n < t.size(); n += 7) {
    if (n > last_brace) break;  // the whole object with or without the trailing newline is valid
    const std::string m = refusal(t.substr(0, n));
    EXPECT_EQ(m.rfind("JSON syntax error at byte ", 0), 0u) << "cut at " << n << ": " << m;
  }
}

TEST(SceneJson, LoadNamesThePath) {
  const std::string path = temp_path("bad.json");
  dgcs::write_file_atomic(path, with([](ojson& j) { j["obstacles"][2]["size"][1] = -0.1; }));
  try {
    (void)dgcs::load_scene(path);
    ADD_FAILURE() << "a bad file loaded";
  } catch (const dgcs::Error& e) {
    EXPECT_EQ(std::string(e.what()), path + ": obstacles[2].size[1]: must be > 0, got -0.1");
  }
  try {
    (void)dgcs::load_scene(temp_path("does-not-exist.json"));
    ADD_FAILURE() << "a missing file loaded";
  } catch (const dgcs::Error& e) {
    EXPECT_NE(std::string(e.what()).find(temp_path("does-not-exist.json")), std::string::npos) << e.what();
  }
}

TEST(SceneJson, SaveThenLoadIsExact) {
  const std::string path = temp_path("saved.json");
  const Scene s = dgcs::sample_pick_place_scene(11);
  dgcs::save_scene(path, s);
  expect_identical(dgcs::load_scene(path), s);
  EXPECT_EQ(dgcs::read_file(path), dgcs::scene_to_json(s));
}

TEST(SceneJson, SaveRefusesAnInvalidSceneAndLeavesTheFileAlone) {
  const std::string path = temp_path("kept.json");
  const Scene good = dgcs::sample_pick_place_scene(12);
  dgcs::save_scene(path, good);
  const std::string before = dgcs::read_file(path);
  Scene bad = good;
  bad.obstacles[0].size.y = -1;
  EXPECT_THROW(dgcs::save_scene(path, bad), dgcs::Error);
  bad = good;
  bad.objects[0].pose.position.x = std::numeric_limits<double>::quiet_NaN();
  try {
    dgcs::save_scene(path, bad);
    ADD_FAILURE() << "a NaN was saved";
  } catch (const dgcs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("objects[0].pose.position[0]"), std::string::npos) << e.what();
  }
  EXPECT_EQ(dgcs::read_file(path), before);
}

// ---- the `dgcs scene` command -------------------------------------------------------------

struct CliResult {
  int code;
  std::string out;
};

CliResult run_cli(const std::string& args) {
  const std::string out = temp_path("cli_output.txt");
  const std::string cmd = std::string("'") + DGCS_CLI + "' " + args + " > '" + out + "' 2>&1";
  const int status = std::system(cmd.c_str());
  std::ifstream in(out);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()};
}

TEST(SceneJsonCli, NewWritesTheSampledSceneAndValidateAcceptsIt) {
  const std::string path = temp_path("cli_new.json");
  std::remove(path.c_str());
  const CliResult r = run_cli("scene new --task pick-place --seed 5 --difficulty easy --out '" + path + "'");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.rfind("wrote " + path + ": pick-place seed 5 (easy), ", 0), 0u) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  expect_identical(dgcs::load_scene(path), dgcs::sample_pick_place_scene(5));
  const CliResult v = run_cli("scene validate '" + path + "'");
  EXPECT_EQ(v.code, 0) << v.out;
  EXPECT_EQ(v.out.rfind("OK " + path + ": pick-place, version 2, seed 5, difficulty easy: 1 robot, ", 0), 0u) << v.out;
}

TEST(SceneJsonCli, NewDefaultsToTheHardPresetAndRecordsIt) {
  const std::string path = temp_path("cli_hard.json");
  std::remove(path.c_str());
  const CliResult r = run_cli("scene new --task handover --seed 5 --out '" + path + "'");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.rfind("wrote " + path + ": handover seed 5 (hard, solvable: the dataset sequence solved it, ", 0), 0u) << r.out;
  EXPECT_EQ(dgcs::load_scene(path).difficulty, "hard");
  const CliResult bad = run_cli("scene new --task handover --seed 5 --difficulty paper --out '" + path + "x'");
  EXPECT_EQ(bad.code, 2) << bad.out;
  EXPECT_NE(bad.out.find("--difficulty: unknown difficulty 'paper' (known: easy, hard"), std::string::npos) << bad.out;
  EXPECT_FALSE(std::ifstream(path + "x").good());
}

TEST(SceneJsonCli, ValidateRefusesAnObjectInsideAnObstacle) {
  const std::string path = temp_path("cli_inside.json");
  dgcs::write_file_atomic(path, with([](ojson& j) {
    j["objects"][0]["pose"]["position"][0] = j["obstacles"][1]["pose"]["position"][0];
    j["objects"][0]["pose"]["position"][1] = j["obstacles"][1]["pose"]["position"][1];
  }));
  const CliResult v = run_cli("scene validate '" + path + "'");
  EXPECT_EQ(v.code, 1) << v.out;
  EXPECT_NE(v.out.find(path + ": objects[0].pose: inside obstacles[1] ('obstacle_1')"), std::string::npos) << v.out;
}

TEST(SceneJsonCli, ValidateReportsTheField) {
  const std::string path = temp_path("cli_bad.json");
  dgcs::write_file_atomic(path, with([](ojson& j) { j["objects"][0]["pose"]["quat_wxyz"] = {2, 0, 0, 0}; }));
  const CliResult v = run_cli("scene validate '" + path + "'");
  EXPECT_EQ(v.code, 1) << v.out;
  EXPECT_NE(v.out.find(path + ": objects[0].pose.quat_wxyz: must be a unit quaternion"), std::string::npos) << v.out;
}

TEST(SceneJsonCli, ValidateAlsoAsksTheTaskModel) {
  // a valid file whose object fits the gripper on no axis: the pick-place model refuses it
  const std::string path = temp_path("cli_wide.json");
  dgcs::write_file_atomic(path, with([](ojson& j) {
    j["objects"][0]["size"] = {0.09, 0.09, 0.09};  // wider than the gripper's 0.08 m on every axis
    j["objects"][0]["pose"]["position"][2] = 0.045;  // resting on the table top
  }));
  const CliResult v = run_cli("scene validate '" + path + "'");
  EXPECT_EQ(v.code, 1) << v.out;
  EXPECT_NE(v.out.find(path + ": a valid scene file, but the pick-place model refuses it: "), std::string::npos) << v.out;
  EXPECT_NE(v.out.find("fits the gripper on no axis"), std::string::npos) << v.out;
}

TEST(SceneJsonCli, RefusesBadArguments) {
  const std::string path = temp_path("cli_never.json");
  std::remove(path.c_str());
  CliResult r = run_cli("scene new --task stacking --seed 1 --out '" + path + "'");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("unknown task 'stacking' (known: pick-place, assembly, handover)"), std::string::npos) << r.out;
  for (const char* seed : {"-1", "1.5", "abc", "18446744073709551616", ""}) {
    r = run_cli(std::string("scene new --task pick-place --seed '") + seed + "' --out '" + path + "'");
    EXPECT_EQ(r.code, 2) << seed << ": " << r.out;
    EXPECT_NE(r.out.find("--seed"), std::string::npos) << r.out;
  }
  r = run_cli("scene new --task pick-place --seed 1");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("missing option --out"), std::string::npos) << r.out;
  r = run_cli("scene frobnicate");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_EQ(std::ifstream(path).good(), false) << "no file is written on an error";
  r = run_cli("scene new --task pick-place --seed 18446744073709551615 --out '" + path + "'");
  EXPECT_EQ(r.code, 0) << r.out;
}

}  // namespace
