#include "dgcs/problem/assembly_problem.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "dgcs/error.h"

namespace dgcs {

namespace as = assembly;

namespace {

BoxGeom<double> box_geom(const Box& b) { return {b.pose.to_pose(), {b.size.x / 2, b.size.y / 2, b.size.z / 2}}; }

// Records the layout of the blocks (their kinds, indices, rows, variables) by one evaluation.
const char* kFamily[as::kNumBlockKinds] = {
    "quat_norm",        "assembly_axis",      "assembly_axis_sign", "assembly_contact", "assembly_on_face",
    "assembly_height",  "grasp_axis",         "grasp_center",       "grasp_on_face",    "grasp_palm_clear",
    "pick_position",    "pick_orientation",   "hold_position",      "hold_orientation", "collision_pick",
    "collision_assembly", "collision_arms",   "object_clear",       "base_table",       "base_base",
    "arm_above_base_plane", "self_collision", "hand_above_table_plane", "collision_arms_pick"};

bool is_inequality(int kind) {
  switch (kind) {
    case as::kAssemblyAxisSign: case as::kAssemblyOnFace: case as::kAssemblyHeight: case as::kGraspOnFace:
    case as::kGraspPalmClear: case as::kCollisionPick: case as::kCollisionAssembly: case as::kCollisionArms:
    case as::kObjectClear: case as::kBaseTable: case as::kBaseBase: case as::kArmAboveBasePlane:
    case as::kSelfCollision: case as::kHandAbovePlane: case as::kCollisionArmsPick:
      return true;
    default:
      return false;
  }
}

RowUnit unit_of(int kind) {
  switch (kind) {
    case as::kQuatNorm: case as::kAssemblyAxis: case as::kAssemblyAxisSign: case as::kGraspAxis: return RowUnit::kAngle;
    case as::kGraspOnFace: return RowUnit::kMetreSquared;
    case as::kPickOrientation: case as::kHoldOrientation: return RowUnit::kHalfAngle;
    default: return RowUnit::kMetre;
  }
}

}  // namespace

as::Params<float> to_float(const as::Params<double>& P) {
  as::Params<float> F;
  for (int a = 0; a < 2; ++a) {
    F.arm[a] = mobile::to_float(P.arm[a]);
    F.object[a] = mobile::to_float(P.object[a]);
    F.object_init[a] = mobile::to_float(P.object_init[a]);
  }
  F.table = mobile::to_float(P.table);
  F.n_obstacles = P.n_obstacles;
  for (int i = 0; i < P.n_obstacles; ++i) F.obstacles[i] = mobile::to_float(P.obstacles[i]);
  F.table_top_z = float(P.table_top_z);
  F.collision_margin = float(P.collision_margin);
  F.finger_pad_half = float(P.finger_pad_half);
  F.self_collision_margin = float(P.self_collision_margin);
  F.contact_half_x = float(P.contact_half_x);
  F.contact_half_z = float(P.contact_half_z);
  F.height_min = float(P.height_min);
  F.height_max = float(P.height_max);
  F.base_radius = float(P.base_radius);
  return F;
}

as::Params<double> make_assembly_params(const Scene& scene, const AssemblyOptions& opt) {
  DGCS_CHECK(scene.task == "assembly", "the scene's task is '" + scene.task + "', not assembly");
  if (scene.robots.size() != 2 || scene.objects.size() != 2 || !scene.goals.empty())
    throw Error("an assembly scene needs exactly two robots, two objects and no goal region (it has " +
                std::to_string(scene.robots.size()) + ", " + std::to_string(scene.objects.size()) + ", " +
                std::to_string(scene.goals.size()) + ")");
  for (const auto& r : scene.robots) {
    if (r.model != "panda") throw Error("assembly: robot '" + r.name + "' is a '" + r.model + "', not a panda");
    if (!r.mobile) throw Error("assembly: robot '" + r.name + "' must be mobile");
  }
  if (int(scene.obstacles.size()) > as::kMaxObstacles)
    throw Error("assembly: at most " + std::to_string(as::kMaxObstacles) + " obstacles, the scene has " +
                std::to_string(scene.obstacles.size()));
  if (!(opt.collision_margin >= 0 && opt.finger_pad_half >= 0 && opt.opening_clearance >= 0 && opt.contact_inset >= 0 &&
        opt.middle_fraction > 0 && opt.middle_fraction <= 1 && opt.height_min <= opt.height_max && opt.base_radius > 0 &&
        opt.self_collision_margin >= 0))
    throw Error("assembly options: margins and insets must be non-negative, middle_fraction in (0, 1], "
                "height_min <= height_max, base_radius > 0");
  mobile::check_two_robot_scene(scene, "assembly");
  as::Params<double> P;
  for (int a = 0; a < 2; ++a) {
    // link0 on the base frame B (whose z = 0 plane is the floor plane of the base: the table top's
    // plane by default), at the nominal base's height
    Posed mount = Posed::identity();
    mount.p.z = scene.robots[a].base.position.z;
    P.arm[a] = mobile::make_arm_geom<double>(mount);
    const Box& obj = scene.objects[a];
    P.object[a] = mobile::make_object_geom<double>(obj.size, opt.opening_clearance, opt.finger_pad_half);
    P.object_init[a] = box_geom(obj);
    const auto& g = P.object[a].graspable;
    if (!(g[0] || g[1] || g[2]))
      throw Error("assembly: the object '" + obj.name + "' fits the gripper on no axis (sides must be <= " +
                  std::to_string(panda::kMaxOpening - opt.opening_clearance) + " m)");
    if (!(g[0] || g[1]))
      throw Error("assembly: the object '" + obj.name + "' (scene.objects[" + std::to_string(a) +
                  "].size) fits the gripper only along its z axis: at the pick one finger would be under it, "
                  "so no listed mode can be feasible");
    // closing along z: not graspable when x or y fits (mobile::drop_z_closing; the modes agree)
    mobile::drop_z_closing(P.object[a]);
  }
  P.table = box_geom(scene.table);
  P.table_top_z = P.table.X_WB.p.z + P.table.half_size.z;
  P.n_obstacles = int(scene.obstacles.size());
  for (int i = 0; i < P.n_obstacles; ++i) P.obstacles[i] = box_geom(scene.obstacles[i]);
  P.collision_margin = opt.collision_margin;
  P.finger_pad_half = opt.finger_pad_half;
  P.self_collision_margin = opt.self_collision_margin;
  const Vec3d h1 = P.object[0].half;
  P.contact_half_x = std::min(h1.x - opt.contact_inset, opt.middle_fraction * h1.x);
  P.contact_half_z = h1.z - opt.contact_inset;
  if (!(P.contact_half_x > 0 && P.contact_half_z > 0))
    throw Error("assembly: object '" + scene.objects[0].name +
                "' is too small for the contact: its x and z sides must exceed twice contact_inset (" +
                std::to_string(2 * opt.contact_inset) + " m)");
  const Vec3d h2 = P.object[1].half;
  if (!(h2.y > opt.contact_inset && h2.z > opt.contact_inset))
    throw Error("assembly: the stem '" + scene.objects[1].name + "' (scene.objects[1].size) is too thin for the "
                "contact: its y and z sides must exceed twice contact_inset (" + std::to_string(2 * opt.contact_inset) +
                " m), they are " + std::to_string(2 * h2.y) + " and " + std::to_string(2 * h2.z) + " m");
  P.height_min = opt.height_min;
  P.height_max = opt.height_max;
  P.base_radius = opt.base_radius;
  return P;
}

AssemblyProblem::AssemblyProblem(const Scene& scene, const AssemblyOptions& options)
    : TaskProblem(make_assembly_params(scene, options), {}), options_(options), scene_(scene) {
  params_f_ = to_float(params_);
  const char* pose = "pose_wxyz";
  variables_ = {
      {"p_1", pose, "X_W1: object 1 at the assembly, in the world (position, quat_wxyz)", 0, 7},
      {"p_2", pose, "X_W2: object 2 at the assembly, in the world (position, quat_wxyz)", 0, 7},
      {"r_a", "base_se2", "robot A's base (x, y, yaw) in the world [m, m, rad]", 0, 3},
      {"r_b", "base_se2", "robot B's base (x, y, yaw) in the world [m, m, rad]", 0, 3},
      {"t_a", pose, "X_1Ga: A's TCP in object 1's frame (position, quat_wxyz)", 0, 7},
      {"t_b", pose, "X_2Gb: B's TCP in object 2's frame (position, quat_wxyz)", 0, 7},
      {"q_a1", "joints", "A's 7 arm joints at its pick [rad]", 0, 7},
      {"q_b1", "joints", "B's 7 arm joints at its pick [rad]", 0, 7},
      {"q_a2", "joints", "A's 7 arm joints at the assembly [rad]", 0, 7},
      {"q_b2", "joints", "B's 7 arm joints at the assembly [rad]", 0, 7}};
  // bounds: poses within 0.5 m of the table's footprint, up to 1.2 m above it; bases in their
  // boxes around the nominal poses; grasps within 0.3 m of the object's centre; joint limits
  const Box& table = scene.table;
  const double tx = table.size.x / 2 + 0.5, ty = table.size.y / 2 + 0.5, tz = params_.table_top_z;
  const Vec3d tc = table.pose.position;
  for (int k = 0; k < 2; ++k) {
    const double lo[7] = {tc.x - tx, tc.y - ty, tz - 0.1, -1, -1, -1, -1};
    const double hi[7] = {tc.x + tx, tc.y + ty, tz + 1.2, 1, 1, 1, 1};
    lower_.insert(lower_.end(), lo, lo + 7);
    upper_.insert(upper_.end(), hi, hi + 7);
  }
  for (int k = 0; k < 2; ++k) {
    double lo[3], hi[3];
    mobile::nominal_base_se2(scene.robots[k].base, nominal_base_[k]);
    mobile::base_box_bounds(nominal_base_[k], options.base_box_xy, options.base_box_yaw, lo, hi,
                            "assembly options: base_box_xy", "assembly options: base_box_yaw");
    lower_.insert(lower_.end(), lo, lo + 3);
    upper_.insert(upper_.end(), hi, hi + 3);
  }
  for (int k = 0; k < 2; ++k) {
    const double lo[7] = {-0.3, -0.3, -0.3, -1, -1, -1, -1}, hi[7] = {0.3, 0.3, 0.3, 1, 1, 1, 1};
    lower_.insert(lower_.end(), lo, lo + 7);
    upper_.insert(upper_.end(), hi, hi + 7);
  }
  for (int rep = 0; rep < 4; ++rep)
    for (int i = 0; i < panda::kArmDof; ++i) {
      lower_.push_back(panda::kJointLower[i]);
      upper_.push_back(panda::kJointUpper[i]);
    }
  sampling_order_ = {{"p_1", {}},
                     {"p_2", {"p_1"}},
                     {"r_a", {"p_1"}},
                     {"r_b", {"p_2", "r_a"}},
                     {"t_a", {"p_1", "r_a"}},
                     {"t_b", {"p_2", "r_b"}},
                     {"q_a1", {"r_a", "t_a"}},
                     {"q_b1", {"r_b", "t_b", "q_a1", "r_a"}},
                     {"q_a2", {"r_a", "t_a", "p_1", "p_2"}},
                     {"q_b2", {"r_b", "t_b", "p_2", "q_a2", "r_a", "p_1"}}};

  // the blocks, recorded from one evaluation at a neutral point
  std::vector<double> x0(as::kNumX, 0.0);
  for (int v : {as::kP1, as::kP2, as::kTA, as::kTB}) x0[as::var_offset(v) + 3] = 1.0;
  for (int v : {as::kQA1, as::kQB1, as::kQA2, as::kQB2})
    for (int i = 0; i < 7; ++i) x0[as::var_offset(v) + i] = panda::kReady[i];
  const int n_box = params_.n_obstacles + 1;
  auto box_name = [&](int box) -> std::string {
    if (box == 0) return "table";
    if (box < n_box) return scene.obstacles[box - 1].name;
    return scene.objects[box - n_box].name;
  };
  const char* arm_name[2] = {"a", "b"};
  const char* quat_name[4] = {"p_1", "p_2", "t_a", "t_b"};
  // grasp_on_face's scale: per arm's object (the block's index)
  double m2_scale[2];
  for (int a = 0; a < 2; ++a) {
    const double half[3] = {params_.object[a].half.x, params_.object[a].half.y, params_.object[a].half.z};
    m2_scale[a] = metre_squared_scale(half, params_.finger_pad_half);
  }
  record_layout(x0, [&](const blocks::BlockEntry& e) {
    std::string name = kFamily[e.kind];
    switch (e.kind) {
      case as::kQuatNorm: name += std::string("[") + quat_name[e.index] + "]"; break;
      case as::kGraspAxis: case as::kGraspCenter: case as::kGraspOnFace: case as::kGraspPalmClear:
      case as::kPickPosition: case as::kPickOrientation: case as::kHoldPosition: case as::kHoldOrientation:
      case as::kBaseTable:
        name += std::string("[") + arm_name[e.index] + "]";
        break;
      case as::kCollisionPick: case as::kCollisionAssembly:
        name += std::string("[") + arm_name[e.index / as::kMaxBoxes] + "," + box_name(e.index % as::kMaxBoxes) + "]";
        break;
      case as::kObjectClear:
        name += "[" + scene.objects[e.index / as::kMaxBoxes].name + "," + box_name(e.index % as::kMaxBoxes) + "]";
        break;
      case as::kArmAboveBasePlane: case as::kSelfCollision: case as::kHandAbovePlane:
        name += std::string("[") + arm_name[e.index / 2] + (e.index % 2 == 0 ? ",pick]" : ",assembly]");
        break;
      default: break;
    }
    const RowUnit unit = unit_of(e.kind);
    return BlockDescription{kFamily[e.kind], name,
                            is_inequality(e.kind) ? ConstraintType::kInequality : ConstraintType::kEquality, unit,
                            unit == RowUnit::kMetreSquared ? m2_scale[e.index] : 0.0};
  });
}

}  // namespace dgcs
