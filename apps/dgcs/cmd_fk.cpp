// `dgcs fk --q q1,...,q7 [--base x,y,yaw]`: the TCP pose of the Panda as JSON.
#include <iomanip>
#include <iostream>
#include <sstream>

#include "cli.h"
#include "dgcs/robot/panda.h"

namespace {

int run_fk(const std::vector<std::string>& argv) {
  using namespace dgcs;
  cli::Args args(argv, {"q", "base"});
  args.expect_positional(0, "no positional arguments");
  const std::vector<double> q = cli::parse_double_list(args.require("q"), "--q");
  if (q.size() != panda::kArmDof)
    throw cli::UsageError{"--q needs 7 joint values, got " + std::to_string(q.size())};
  for (int i = 0; i < panda::kArmDof; ++i)
    if (q[i] < panda::kJointLower[i] || q[i] > panda::kJointUpper[i])
      std::cerr << "dgcs fk: warning: q" << i + 1 << " = " << q[i] << " is outside its limits ["
                << panda::kJointLower[i] << ", " << panda::kJointUpper[i] << "]\n";
  std::vector<double> base;
  if (auto b = args.get("base")) {
    base = cli::parse_double_list(*b, "--base");
    if (base.size() != 3) throw cli::UsageError{"--base needs x,y,yaw"};
  }
  panda::Kinematics<double> k;
  forward_kinematics(q.data(), base.empty() ? nullptr : base.data(), Posed::identity(), k);
  const Posed& X = k.X_W[panda::kTcp];
  Quatd qt = k.quat_W[panda::kTcp];
  if (qt.w < 0) qt = {-qt.w, -qt.x, -qt.y, -qt.z};
  std::ostringstream os;
  os << std::setprecision(10) << "{\"position\": [" << X.p.x << ", " << X.p.y << ", " << X.p.z << "], \"quat_wxyz\": ["
     << qt.w << ", " << qt.x << ", " << qt.y << ", " << qt.z << "]}";
  std::cout << os.str() << "\n";
  return 0;
}

const bool registered = dgcs::cli::register_command(
    {"fk", "forward kinematics: the Panda's TCP pose for given joints (JSON)",
     "dgcs fk --q q1,...,q7 [--base x,y,yaw]   (radians; metres; the base frame is the world)", run_fk});

}  // namespace
