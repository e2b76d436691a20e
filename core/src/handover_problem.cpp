#include "dgcs/problem/handover_problem.h"

#include <cmath>

#include "dgcs/error.h"

namespace dgcs {

namespace ho = handover;

namespace {

BoxGeom<double> box_geom(const Box& b) { return {b.pose.to_pose(), {b.size.x / 2, b.size.y / 2, b.size.z / 2}}; }

// The float parameters: the double ones rounded (the geometry too, so that graspability and the
// object's spheres are decided once, in double, and float agrees at the boundaries).
ho::Params<float> to_float(const ho::Params<double>& P) {
  ho::Params<float> F;
  for (int a = 0; a < 2; ++a) F.arm[a] = mobile::to_float(P.arm[a]);
  F.object = mobile::to_float(P.object);
  F.table = mobile::to_float(P.table);
  F.n_obstacles = P.n_obstacles;
  for (int i = 0; i < P.n_obstacles; ++i) F.obstacles[i] = mobile::to_float(P.obstacles[i]);
  F.object_init = mobile::to_float(P.object_init);
  F.X_WG = mobile::to_float(P.X_WG);
  F.goal_half[0] = float(P.goal_half[0]);
  F.goal_half[1] = float(P.goal_half[1]);
  F.table_top_z = float(P.table_top_z);
  F.collision_margin = float(P.collision_margin);
  F.finger_pad_half = float(P.finger_pad_half);
  F.self_collision_margin = float(P.self_collision_margin);
  F.base_radius = float(P.base_radius);
  return F;
}

const char* kFamily[ho::kNumBlockKinds] = {
    "quat_norm",           "place_upright",        "place_height",          "place_in_goal",
    "grasp_axis",          "grasp_center",         "grasp_on_face",         "grasp_palm_clear",
    "pick_position",       "pick_orientation",     "handover_position",     "handover_orientation",
    "place_position",      "place_orientation",    "collision_pick",        "collision_handover_a",
    "collision_handover_b", "collision_place",     "collision_pick_object", "collision_arms",
    "collision_handover_object", "collision_place_object", "object_handover_clear", "object_place_clear",
    "base_table",          "base_base",            "arm_above_base_plane",  "self_collision",
    "hand_above_table_plane"};

bool is_inequality(int kind) {
  switch (kind) {
    case ho::kPlaceInGoal: case ho::kGraspOnFace: case ho::kGraspPalmClear: case ho::kCollisionPick:
    case ho::kCollisionHandoverA: case ho::kCollisionHandoverB: case ho::kCollisionPlace:
    case ho::kCollisionPickObject: case ho::kCollisionArms: case ho::kCollisionHandoverObject:
    case ho::kCollisionPlaceObject: case ho::kObjectHandoverClear: case ho::kObjectPlaceClear:
    case ho::kBaseTable: case ho::kBaseBase: case ho::kArmAboveBasePlane: case ho::kSelfCollision:
    case ho::kHandAbovePlane:
      return true;
    default:
      return false;
  }
}

RowUnit unit_of(int kind) {
  switch (kind) {
    case ho::kQuatNorm: case ho::kPlaceUpright: case ho::kGraspAxis: return RowUnit::kAngle;
    case ho::kGraspOnFace: return RowUnit::kMetreSquared;
    case ho::kPickOrientation: case ho::kHandoverOrientation: case ho::kPlaceOrientation: return RowUnit::kHalfAngle;
    default: return RowUnit::kMetre;
  }
}

const char* const kVarNames[ho::kNumVars] = {"p_h", "p", "r_a", "r_b", "t_a", "t_b", "q_a1", "q_a2", "q_b2", "q_b3"};

}  // namespace

ho::Params<double> make_handover_params(const Scene& scene, const HandoverOptions& opt) {
  DGCS_CHECK(scene.task == "handover", "the scene's task is '" + scene.task + "', not handover");
  if (scene.robots.size() != 2 || scene.objects.size() != 1 || scene.goals.size() != 1)
    throw Error("a handover scene needs exactly two robots, one object and one goal region");
  for (int a = 0; a < 2; ++a) {
    if (!scene.robots[a].mobile) throw Error("handover: robot " + std::to_string(a) + " ('" + scene.robots[a].name + "') must be mobile");
    if (scene.robots[a].model != "panda")
      throw Error("handover: robot model '" + scene.robots[a].model + "' is not known (known: panda)");
  }
  if (int(scene.obstacles.size()) > ho::kMaxObstacles)
    throw Error("handover: at most " + std::to_string(ho::kMaxObstacles) + " obstacles, the scene has " +
                std::to_string(scene.obstacles.size()));
  if (!(opt.collision_margin >= 0 && opt.finger_pad_half >= 0 && opt.opening_clearance >= 0 && opt.base_radius >= 0 &&
        opt.self_collision_margin >= 0))
    throw Error("handover options must be non-negative");
  mobile::check_two_robot_scene(scene, "handover");
  ho::Params<double> P;
  for (int a = 0; a < 2; ++a) {
    // link0 on the base at the nominal base's height (the table top's plane: z = 0)
    const Posed X_mount{Mat3d::identity(), {0, 0, scene.robots[a].base.position.z}};
    P.arm[a] = mobile::make_arm_geom<double>(X_mount);
  }
  const Box& obj = scene.objects[0];
  P.object = mobile::make_object_geom<double>(obj.size, opt.opening_clearance, opt.finger_pad_half);
  if (!mobile::any_graspable(P.object))
    throw Error("handover: the object '" + obj.name + "' fits the gripper on no axis (sides must be <= " +
                std::to_string(panda::kMaxOpening - opt.opening_clearance) + " m)");
  if (!(P.object.graspable[0] || P.object.graspable[1]))
    throw Error("handover: the object '" + obj.name + "' (scene.objects[0].size) fits the gripper only along its z "
                "axis: the hand would reach into the table at the pick and the place, so no mode can be feasible");
  // closing along z: not graspable when x or y fits (mobile::drop_z_closing; handover_modes agree)
  mobile::drop_z_closing(P.object);
  P.table = box_geom(scene.table);
  P.table_top_z = P.table.X_WB.p.z + P.table.half_size.z;
  P.n_obstacles = int(scene.obstacles.size());
  for (int i = 0; i < P.n_obstacles; ++i) P.obstacles[i] = box_geom(scene.obstacles[i]);
  P.object_init = box_geom(obj);
  P.X_WG = scene.goals[0].pose.to_pose();
  P.goal_half[0] = scene.goals[0].size[0] / 2;
  P.goal_half[1] = scene.goals[0].size[1] / 2;
  P.collision_margin = opt.collision_margin;
  P.finger_pad_half = opt.finger_pad_half;
  P.self_collision_margin = opt.self_collision_margin;
  P.base_radius = opt.base_radius;
  return P;
}

HandoverProblem::HandoverProblem(const Scene& scene, const HandoverOptions& options)
    : TaskProblem(make_handover_params(scene, options), {}), options_(options) {
  params_f_ = to_float(params_);
  double base_lo[2][3], base_hi[2][3];
  for (int a = 0; a < 2; ++a) {
    mobile::nominal_base_se2(scene.robots[a].base, nominal_base_[a]);
    mobile::base_box_bounds(nominal_base_[a], options.base_box_xy, options.base_box_yaw, base_lo[a], base_hi[a],
                            "handover options: base_box_xy", "handover options: base_box_yaw");
  }
  const char* meaning[ho::kNumVars] = {
      "X_WH: the object at the handover (position, quat_wxyz)",
      "X_WP: the object's placement in the world (position, quat_wxyz)",
      "robot A's base (x, y, yaw) [m, m, rad]",
      "robot B's base (x, y, yaw) [m, m, rad]",
      "X_OGa: A's grasp, its TCP in the object's frame (position, quat_wxyz)",
      "X_OGb: B's grasp, its TCP in the object's frame (position, quat_wxyz)",
      "robot A's 7 joints at the pick [rad]",
      "robot A's 7 joints at the handover [rad]",
      "robot B's 7 joints at the handover [rad]",
      "robot B's 7 joints at the place [rad]"};
  for (int v = 0; v < ho::kNumVars; ++v) {
    const char* kind = v == ho::kRa || v == ho::kRb ? "base_se2" : (v >= ho::kQa1 ? "joints" : "pose_wxyz");
    variables_.push_back({kVarNames[v], kind, meaning[v], 0, ho::var_size(v)});
  }
  // bounds: object poses over the table's footprint +- 0.5 m, grasps near the object, bases in
  // their boxes around the nominal poses, joint limits
  const Vec3d tc = params_.table.X_WB.p;
  const double tx = params_.table.half_size.x + 0.5, ty = params_.table.half_size.y + 0.5, tz = params_.table_top_z;
  for (int v = 0; v < ho::kNumVars; ++v) {
    if (v == ho::kPh || v == ho::kP) {
      lower_.insert(lower_.end(), {tc.x - tx, tc.y - ty, tz - 0.1, -1, -1, -1, -1});
      upper_.insert(upper_.end(), {tc.x + tx, tc.y + ty, tz + 1.2, 1, 1, 1, 1});
    } else if (v == ho::kRa || v == ho::kRb) {
      const int a = v == ho::kRa ? 0 : 1;
      lower_.insert(lower_.end(), base_lo[a], base_lo[a] + 3);
      upper_.insert(upper_.end(), base_hi[a], base_hi[a] + 3);
    } else if (v == ho::kTa || v == ho::kTb) {
      lower_.insert(lower_.end(), {-0.3, -0.3, -0.3, -1, -1, -1, -1});
      upper_.insert(upper_.end(), {0.3, 0.3, 0.3, 1, 1, 1, 1});
    } else {
      lower_.insert(lower_.end(), std::begin(panda::kJointLower), std::end(panda::kJointLower));
      upper_.insert(upper_.end(), std::begin(panda::kJointUpper), std::end(panda::kJointUpper));
    }
  }
  sampling_order_ = {{"p_h", {}},
                     {"p", {}},
                     {"r_a", {"p_h"}},
                     {"r_b", {"p_h", "p", "r_a"}},
                     {"t_a", {"p_h", "r_a"}},
                     {"t_b", {"p_h", "r_b", "t_a"}},
                     {"q_a1", {"r_a", "t_a"}},
                     {"q_a2", {"r_a", "t_a", "p_h"}},
                     {"q_b2", {"r_b", "t_b", "p_h", "q_a2", "r_a"}},
                     {"q_b3", {"r_b", "t_b", "p"}}};

  // the blocks, recorded from one evaluation at a neutral point
  std::vector<double> x0(ho::kNumX, 0.0);
  for (int v : {ho::kPh, ho::kP, ho::kTa, ho::kTb}) x0[ho::var_offset(v) + 3] = 1.0;
  for (int v : {ho::kQa1, ho::kQa2, ho::kQb2, ho::kQb3})
    for (int i = 0; i < 7; ++i) x0[ho::var_offset(v) + i] = panda::kReady[i];
  auto box_name = [&](int box) -> std::string { return box == 0 ? "table" : scene.obstacles[box - 1].name; };
  const double half[3] = {params_.object.half.x, params_.object.half.y, params_.object.half.z};
  const double m2_scale = metre_squared_scale(half, params_.finger_pad_half);
  record_layout(x0, [&](const blocks::BlockEntry& e) {
    std::string name = kFamily[e.kind];
    switch (e.kind) {
      case ho::kQuatNorm: name += std::string("[") + kVarNames[e.index] + "]"; break;
      case ho::kGraspAxis: case ho::kGraspCenter: case ho::kGraspOnFace: case ho::kGraspPalmClear:
      case ho::kHandoverPosition: case ho::kHandoverOrientation: case ho::kCollisionHandoverObject:
      case ho::kBaseTable:
        name += e.index == 0 ? "[a]" : "[b]";
        break;
      case ho::kCollisionPick: case ho::kCollisionHandoverA: case ho::kCollisionHandoverB:
      case ho::kCollisionPlace: case ho::kObjectHandoverClear:
        name += "[" + box_name(e.index) + "]";
        break;
      case ho::kObjectPlaceClear: name += "[" + scene.obstacles[e.index].name + "]"; break;
      case ho::kCollisionPickObject: name += "[" + scene.objects[0].name + "]"; break;
      case ho::kArmAboveBasePlane: case ho::kSelfCollision: case ho::kHandAbovePlane: {
        const char* config[4] = {"[pick]", "[handover_a]", "[handover_b]", "[place]"};
        name += config[e.index];
        break;
      }
      default: break;
    }
    const RowUnit unit = unit_of(e.kind);
    return BlockDescription{kFamily[e.kind], name,
                            is_inequality(e.kind) ? ConstraintType::kInequality : ConstraintType::kEquality, unit,
                            unit == RowUnit::kMetreSquared ? m2_scale : 0.0};
  });
}

}  // namespace dgcs
