// `ferroclimb run` over recorded sequences: the report's figures, the map and pictures, bad frames
// counted and skipped, and a run that cannot produce anything leaves nothing behind.

#include <nlohmann/json.hpp>

#include "common/program_test.h"

namespace ferroclimb::test {
namespace {

class RunCli : public ProgramTest {};

TEST_F(RunCli, BuildsAMapAndAReportFromASimulatedSequence) {
  ASSERT_EQ(
      run("dataset generate --scene ground_to_wall --frames 6 --out " + path("seq")).exit_code, 0);
  const Result r = run("run " + path("seq") + " --out " + path("out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/report.json")));
  EXPECT_EQ(j["frames"]["total"], 6);
  EXPECT_EQ(j["frames"]["integrated"], 6);
  EXPECT_TRUE(j["frames"]["skipped"].empty());
  EXPECT_GT(j["map"]["surface_voxels"].get<int>(), 1000);
  EXPECT_GE(j["map"]["planes"].get<int>(), 2) << "ground and wall";
  EXPECT_GE(j["accuracy"]["correct_rate"].get<double>(), 0.95);
  EXPECT_LT(j["accuracy"]["max_normal_error_deg"].get<double>(), 2.0);
  EXPECT_EQ(j["per_frame"].size(), 6u);
  EXPECT_TRUE(j["timing_ms"]["segmentation"].contains("median"));
  for (const char* f : {"map.ot", "map.ply", "map.bt", "map.png", "frame_first.png",
                        "frame_last.png", "timing.png"}) {
    EXPECT_TRUE(fs::exists(path(std::string("out/") + f))) << f;
  }
  EXPECT_NE(r.err.find("frame 6/6"), std::string::npos) << "progress line";
}

TEST_F(RunCli, CountsAndSkipsACorruptFrame) {
  ASSERT_EQ(run("dataset generate --scene wall --frames 4 --out " + path("seq")).exit_code, 0);
  write(path("seq/frames/000001.pcd"), "VERSION 0.7\nFIELDS x y z\nthis is not a cloud\n");
  const Result r = run("run " + path("seq") + " --out " + path("out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/report.json")));
  ASSERT_EQ(j["frames"]["skipped"].size(), 1u);
  EXPECT_EQ(j["frames"]["skipped"][0]["frame"], 1);
  EXPECT_NE(j["frames"]["skipped"][0]["reason"].get<std::string>().find("000001.pcd"),
            std::string::npos);
  EXPECT_EQ(j["frames"]["integrated"], 3);
}

TEST_F(RunCli, RejectsASequenceWhosePosesDoNotCoverItsFrames) {
  ASSERT_EQ(run("dataset generate --scene wall --frames 3 --out " + path("seq")).exit_code, 0);
  std::string poses = read(path("seq/poses.csv"));
  poses = poses.substr(0, poses.rfind('\n', poses.size() - 2) + 1);  // drop the last frame's pose
  write(path("seq/poses.csv"), poses);
  expectBadInput("run " + path("seq") + " --out " + path("out"), path("seq/poses.csv"));
  expectNothingNamed("out");
}

TEST_F(RunCli, RunsOnASingleRealCaptureWithoutAPose) {
  const Result r = run("run " + kSource + "/datasets/real/capture0002.pcd --out " + path("out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/report.json")));
  EXPECT_EQ(j["frames"]["processed"], 1);
  EXPECT_EQ(j["frames"]["integrated"], 0) << "no pose, no map";
  EXPECT_GT(j["per_frame"][0]["planes"].get<int>(), 3);
}

TEST_F(RunCli, AnAllBadSequenceFailsAndLeavesNothing) {
  ASSERT_EQ(run("dataset generate --scene wall --frames 2 --out " + path("seq")).exit_code, 0);
  write(path("seq/frames/000000.pcd"), "garbage");
  write(path("seq/frames/000001.pcd"), "garbage");
  const Result r = run("run " + path("seq") + " --out " + path("out"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("every frame was skipped"), std::string::npos) << r.err;
  expectNothingNamed("out");
}

TEST_F(RunCli, NeverReplacesAFolderThatIsNotAnEarlierRun) {
  fs::create_directories(path("mine"));
  write(path("mine/thesis.tex"), "precious");
  expectBadInput("run " + kSource + "/datasets/real/capture0002.pcd --out " + path("mine"),
                 path("mine"));
  EXPECT_EQ(read(path("mine/thesis.tex")), "precious");
}

}  // namespace
}  // namespace ferroclimb::test
