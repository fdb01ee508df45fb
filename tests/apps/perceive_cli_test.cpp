// `ferroclimb perceive` as a user runs it: the JSON contract of ARCHITECTURE.md on a real capture
// and on a simulated frame, and exit 2 with the file named for bad input.

#include <nlohmann/json.hpp>

#include "common/program_test.h"

namespace ferroclimb::test {
namespace {

class PerceiveCli : public ProgramTest {};

TEST_F(PerceiveCli, WritesPlanesCornersAndQualityOfARealCapture) {
  const Result r =
      run("perceive " + kSource + "/datasets/real/frame_20121214T142255.814212.pcd --out " +
          path("planes.json") + " --image " + path("overlay.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(path("planes.json")));
  ASSERT_GE(j["planes"].size(), 3u);
  for (const auto& p : j["planes"]) {
    for (const char* key : {"id", "normal", "d", "centroid", "inliers", "rms", "area", "quality"}) {
      EXPECT_TRUE(p.contains(key)) << key;
    }
    const double n = std::hypot(p["normal"][0].get<double>(), p["normal"][1].get<double>(),
                                p["normal"][2].get<double>());
    EXPECT_NEAR(n, 1.0, 1e-9);
    EXPECT_GT(p["d"].get<double>(), 0.0) << "normal faces the sensor";
  }
  ASSERT_FALSE(j["corners"].empty());
  for (const auto& c : j["corners"]) {
    for (const char* key : {"planes", "type", "point", "direction", "angle_deg"})
      EXPECT_TRUE(c.contains(key)) << key;
  }
  EXPECT_TRUE(j["timing_ms"].contains("total"));
  EXPECT_TRUE(j.contains("upcoming_surface"));
  EXPECT_TRUE(fs::exists(path("overlay.png")));
}

TEST_F(PerceiveCli, ReportsTheConcaveCornerAheadInASimulatedFrame) {
  ASSERT_EQ(
      run("dataset generate --scene ground_to_wall --frames 1 --out " + path("seq")).exit_code, 0);
  const Result r = run("perceive " + path("seq") + " --out " + path("planes.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(path("planes.json")));
  ASSERT_TRUE(j.contains("corner_ahead")) << j.dump(1);
  EXPECT_NEAR(j["corner_ahead"]["angle_deg"].get<double>(), 90.0, 2.0);
  EXPECT_GT(j["corner_ahead"]["distance_m"].get<double>(), 0.3);
}

TEST_F(PerceiveCli, BadInputsExitTwoNamingTheFile) {
  expectBadInput("perceive " + path("missing.pcd") + " --out " + path("p.json"),
                 path("missing.pcd"));
  write(path("truncated.pcd"),
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4\nHEIGHT 1\nDATA ascii\n1 2\n");
  expectBadInput("perceive " + path("truncated.pcd") + " --out " + path("p.json"),
                 path("truncated.pcd"));
  std::string nan_cloud =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4\nHEIGHT 2\n"
      "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 8\nDATA ascii\n";
  for (int i = 0; i < 8; ++i) nan_cloud += "nan nan nan\n";
  write(path("nan.pcd"), nan_cloud);
  expectBadInput("perceive " + path("nan.pcd") + " --out " + path("p.json"), path("nan.pcd"));
  EXPECT_FALSE(fs::exists(path("p.json"))) << "nothing written for bad input";
}

}  // namespace
}  // namespace ferroclimb::test
