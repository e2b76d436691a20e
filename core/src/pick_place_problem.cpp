#include "dgcs/problem/pick_place_problem.h"

#include <algorithm>
#include <cmath>

#include "dgcs/error.h"

namespace dgcs {

namespace pp = pick_place;

const char* panda_body_name(int body) {
  static const char* names[panda::kNumBodies + 1] = {"link0", "link1", "link2", "link3",       "link4",        "link5",
                                                     "link6", "link7", "hand",  "finger_left", "finger_right", "robot"};
  DGCS_CHECK(body >= 0 && body <= panda::kNumBodies, "body index out of range");
  return names[body];
}

namespace {

BoxGeom<double> box_geom(const Box& b) {
  return {b.pose.to_pose(), {b.size.x / 2, b.size.y / 2, b.size.z / 2}};
}

template <class U, class T> Vec3<U> cast(Vec3<T> v) { return {U(v.x), U(v.y), U(v.z)}; }
template <class U, class T> Pose<U> cast(const Pose<T>& X) {
  Pose<U> Y;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Y.R.m[i][j] = U(X.R.m[i][j]);
  Y.p = cast<U>(X.p);
  return Y;
}
template <class U, class T> BoxGeom<U> cast(const BoxGeom<T>& b) { return {cast<U>(b.X_WB), cast<U>(b.half_size)}; }

pp::Params<float> to_float(const pp::Params<double>& P) {
  pp::Params<float> F;
  F.X_W_base = cast<float>(P.X_W_base);
  F.table = cast<float>(P.table);
  F.n_obstacles = P.n_obstacles;
  for (int i = 0; i < P.n_obstacles; ++i) F.obstacles[i] = cast<float>(P.obstacles[i]);
  F.object_init = cast<float>(P.object_init);
  F.object_half = cast<float>(P.object_half);
  F.X_WG = cast<float>(P.X_WG);
  F.goal_half[0] = float(P.goal_half[0]);
  F.goal_half[1] = float(P.goal_half[1]);
  F.table_top_z = float(P.table_top_z);
  F.collision_margin = float(P.collision_margin);
  F.finger_pad_half = float(P.finger_pad_half);
  F.collision_per_box = P.collision_per_box;
  F.self_collision_margin = float(P.self_collision_margin);
  for (int k = 0; k < 3; ++k) F.graspable[k] = P.graspable[k];
  F.object = mobile::to_float(P.object);
  static_cast<mobile::ArmGeom<float>&>(F) = mobile::to_float(static_cast<const mobile::ArmGeom<double>&>(P));
  return F;
}

// Records the layout of the blocks (their kinds, indices, rows, variables) by one evaluation.
const char* kFamily[pp::kNumBlockKinds] = {
    "p_quat_norm",    "t_quat_norm",      "place_upright",  "place_height",      "place_in_goal",
    "grasp_axis",     "grasp_center",     "grasp_on_face",  "grasp_palm_clear",  "pick_position",
    "pick_orientation", "place_position", "place_orientation", "collision_pick", "collision_place",
    "object_place_clear", "collision_place_object", "self_collision", "hand_above_table_plane"};

bool is_inequality(int kind) {
  return kind == pp::kPlaceInGoal || kind == pp::kGraspOnFace || kind == pp::kGraspPalmClear ||
         kind == pp::kCollisionPick || kind == pp::kCollisionPlace || kind == pp::kObjectPlaceClear ||
         kind == pp::kCollisionPlaceObject || kind == pp::kSelfCollision || kind == pp::kHandAbovePlane;
}

// What the rows of a block measure (docs/constraints.md, "Row scales").
RowUnit unit_of(int kind) {
  switch (kind) {
    case pp::kPQuatNorm: case pp::kTQuatNorm: case pp::kPlaceUpright: case pp::kGraspAxis: return RowUnit::kAngle;
    case pp::kPickOrientation: case pp::kPlaceOrientation: return RowUnit::kHalfAngle;
    case pp::kGraspOnFace: return RowUnit::kMetreSquared;
    default: return RowUnit::kMetre;
  }
}

}  // namespace

pp::Params<double> make_pick_place_params(const Scene& scene, const PickPlaceOptions& opt) {
  DGCS_CHECK(scene.task == "pick-place", "the scene's task is '" + scene.task + "', not pick-place");
  if (scene.robots.size() != 1 || scene.objects.size() != 1 || scene.goals.size() != 1)
    throw Error("a pick-place scene needs exactly one robot, one object and one goal region");
  if (scene.robots[0].mobile) throw Error("pick-place: the robot must have a fixed base");
  if (int(scene.obstacles.size()) > pp::kMaxObstacles)
    throw Error("pick-place: at most " + std::to_string(pp::kMaxObstacles) + " obstacles, the scene has " +
                std::to_string(scene.obstacles.size()));
  if (!(opt.collision_margin >= 0 && opt.finger_pad_half >= 0 && opt.opening_clearance >= 0))
    throw Error("pick-place options must be non-negative");
  pp::Params<double> P;
  P.X_W_base = scene.robots[0].base.to_pose();
  P.table = box_geom(scene.table);
  P.table_top_z = P.table.X_WB.p.z + P.table.half_size.z;
  P.n_obstacles = int(scene.obstacles.size());
  for (int i = 0; i < P.n_obstacles; ++i) P.obstacles[i] = box_geom(scene.obstacles[i]);
  const Box& obj = scene.objects[0];
  P.object_init = box_geom(obj);
  P.object_half = P.object_init.half_size;
  P.X_WG = scene.goals[0].pose.to_pose();
  P.goal_half[0] = scene.goals[0].size[0] / 2;
  P.goal_half[1] = scene.goals[0].size[1] / 2;
  P.collision_margin = opt.collision_margin;
  P.finger_pad_half = opt.finger_pad_half;
  if (opt.collision_rows != "per-body" && opt.collision_rows != "per-box")
    throw Error("pick-place option collision_rows: '" + opt.collision_rows + "' (known: per-body, per-box)");
  P.collision_per_box = opt.collision_rows == "per-box";
  if (!(opt.self_collision_margin >= 0)) throw Error("pick-place option self_collision_margin must be non-negative");
  P.self_collision_margin = opt.self_collision_margin;
  // the object: graspable axes (the finger pads fit the faces), its spheres for the placement rows
  P.object = mobile::make_object_geom<double>(obj.size, opt.opening_clearance, opt.finger_pad_half);
  if (!mobile::any_graspable(P.object))
    throw Error("pick-place: the object '" + obj.name + "' fits the gripper on no axis (sides must be <= " +
                std::to_string(panda::kMaxOpening - opt.opening_clearance) + " m)");
  if (!(P.object.graspable[0] || P.object.graspable[1]))
    throw Error("pick-place: the object '" + obj.name + "' (scene.objects[0].size) fits the gripper only along its z "
                "axis: resting on the table, one finger would be under it at the pick and the place");
  // closing along z: one finger under the resting object; not graspable when x or y fits
  mobile::drop_z_closing(P.object);
  for (int k = 0; k < 3; ++k) P.graspable[k] = P.object.graspable[k];
  static_cast<mobile::ArmGeom<double>&>(P) = mobile::make_arm_geom<double>(P.X_W_base);
  return P;
}

PickPlaceProblem::PickPlaceProblem(const Scene& scene, const PickPlaceOptions& options)
    : TaskProblem(make_pick_place_params(scene, options), {}), options_(options) {
  params_f_ = to_float(params_);
  variables_ = {{"p", "pose_wxyz", "X_WP: the object's placement in the world (position, quat_wxyz)", 0, 7},
                {"t", "pose_wxyz", "X_OG: the TCP frame in the object's frame (position, quat_wxyz)", 0, 7},
                {"q1", "joints", "the arm's 7 joints at the pick [rad]", 0, 7},
                {"q2", "joints", "the arm's 7 joints at the place [rad]", 0, 7}};
  // bounds: placement on the table, a grasp within reach of the object, joint limits
  const Box& table = scene.table;
  const double tx = table.size.x / 2, ty = table.size.y / 2, tz = params_.table_top_z;
  const Vec3d tc = table.pose.position;
  lower_ = {tc.x - tx, tc.y - ty, tz, -1, -1, -1, -1, -0.3, -0.3, -0.3, -1, -1, -1, -1};
  upper_ = {tc.x + tx, tc.y + ty, tz + 1.0, 1, 1, 1, 1, 0.3, 0.3, 0.3, 1, 1, 1, 1};
  for (int rep = 0; rep < 2; ++rep)
    for (int i = 0; i < panda::kArmDof; ++i) {
      lower_.push_back(panda::kJointLower[i]);
      upper_.push_back(panda::kJointUpper[i]);
    }
  sampling_order_ = {{"p", {}}, {"t", {"p"}}, {"q1", {"t"}}, {"q2", {"t", "p"}}};

  // the blocks, recorded from one evaluation at a neutral point
  std::vector<double> x0(pp::kNumX, 0.0);
  x0[3] = x0[10] = 1.0;
  for (int i = 0; i < 7; ++i) x0[14 + i] = x0[21 + i] = panda::kReady[i];
  auto box_name = [&](int box) -> std::string {
    if (box == 0) return "table";
    if (box <= params_.n_obstacles) return scene.obstacles[box - 1].name;
    return scene.objects[0].name;
  };
  const double half[3] = {params_.object_half.x, params_.object_half.y, params_.object_half.z};
  const double m2_scale = metre_squared_scale(half, params_.finger_pad_half);
  record_layout(x0, [&](const blocks::BlockEntry& e) {
    std::string name = kFamily[e.kind];
    if (e.kind == pp::kCollisionPick || e.kind == pp::kCollisionPlace)
      name += std::string("[") + panda_body_name(e.index / pp::kMaxBoxes) + "," + box_name(e.index % pp::kMaxBoxes) + "]";
    else if (e.kind == pp::kObjectPlaceClear)
      name += "[" + scene.obstacles[e.index].name + "]";
    else if (e.kind == pp::kSelfCollision || e.kind == pp::kHandAbovePlane)
      name += e.index == 0 ? "[pick]" : "[place]";
    else if (e.kind == pp::kCollisionPlaceObject)
      name += "[" + scene.objects[0].name + "]";
    const RowUnit unit = unit_of(e.kind);
    return BlockDescription{kFamily[e.kind], name,
                            is_inequality(e.kind) ? ConstraintType::kInequality : ConstraintType::kEquality, unit,
                            unit == RowUnit::kMetreSquared ? m2_scale : 0.0};
  });
}

}  // namespace dgcs
