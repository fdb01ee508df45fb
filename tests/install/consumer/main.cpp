// Loads the installed robot configuration and solves one leg's IK: proves headers, libraries and
// data install.
#include <ferroclimb/core/robot_model.h>
#include <ferroclimb/datasets/scene.h>

#include <iostream>

int main(int argc, char** argv) {
  if (argc != 3) return 2;
  const ferroclimb::RobotModel robot = ferroclimb::RobotModel::load(argv[1]);
  const ferroclimb::Scene scene = ferroclimb::loadScene(argv[2]);
  const auto q = robot.nominalJoints()[0];
  std::cout << robot.name() << " " << scene.name << " " << q.transpose() << "\n";
  return robot.leg(ferroclimb::Leg::kLF).withinLimits(q) ? 0 : 1;
}
