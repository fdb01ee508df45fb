#pragma once
// Generation of the MuJoCo model (MJCF text) of the robot on a scene, and the names SimWorld looks
// its parts up by. Private to sim/.

#include <string>

#include "ferroclimb/core/legs.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/sim/sim_world.h"

namespace ferroclimb::mjcf {

/// MJCF of `robot` on `scene`. Scene solid i is the geom solidGeomName(i). InputError on a solid
/// with a non-positive size or a bad configuration value.
std::string buildModel(const Scene& scene, const RobotModel& robot, const SimConfig& config);

std::string solidGeomName(int solid_index);
/// Joints of leg `leg`: j = 0 hip yaw, 1 hip pitch, 2 knee.
std::string jointName(Leg leg, int j);
/// Passive ankle joints: a = 0 tilt about the tibia's y axis, 1 tilt about its z axis, 2 bearing
/// about the foot axis.
std::string ankleJointName(Leg leg, int a);
std::string motorName(Leg leg, int j);
std::string magnetName(Leg leg);
std::string footBodyName(Leg leg);
std::string tibiaBodyName(Leg leg);
/// The contact spheres around the rim of a magnet pad's face, c = 0..kPadContacts-1.
constexpr int kPadContacts = 8;
std::string padGeomName(Leg leg, int c);
std::string faceSiteName(Leg leg);

constexpr const char* kBaseBody = "base";
constexpr const char* kImuSite = "imu";

/// Geom groups: the structure, the magnet pads, every other part of the robot.
constexpr int kSceneGroup = 0;
constexpr int kPadGroup = 1;
constexpr int kRobotGroup = 2;

}  // namespace ferroclimb::mjcf
