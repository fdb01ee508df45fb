// The `ferroclimb dataset` subcommands, run as a user runs them: exit codes, one-line messages
// naming the bad file, the files written, and nothing half-written when a run fails.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "common/program_test.h"
#include "ferroclimb/core/yaml_reader.h"

namespace {

namespace fs = std::filesystem;

using ferroclimb::test::kProgram;
using ferroclimb::test::kSource;
using ferroclimb::test::Result;

class DatasetCli : public ferroclimb::test::ProgramTest {};

TEST_F(DatasetCli, GenerateWritesAValidSequenceFolder) {
  const Result r =
      run("dataset generate --scene wall_to_ceiling --out " + path("seq") + " --frames 2 --seed 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("2 frames"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("frame 2/2"), std::string::npos) << r.err;  // the progress line
  const ferroclimb::YamlObject meta = ferroclimb::YamlObject::loadFile(path("seq/meta.yaml"));
  EXPECT_EQ(meta.getInt("format"), 1);
  EXPECT_EQ(meta.getInt("frame_count"), 2);
  EXPECT_NE(meta.getString("scene").find("wall_to_ceiling.yaml"), std::string::npos);
  EXPECT_EQ(meta.getObject("source").getString("type"), "generator");
  const ferroclimb::YamlObject camera = ferroclimb::YamlObject::loadFile(path("seq/camera.yaml"));
  EXPECT_EQ(camera.getInt("width"), 848);
  EXPECT_EQ(camera.getInt("height"), 480);
  for (const char* file :
       {"frames/000000.pcd", "frames/000001.pcd", "poses.csv", "truth/planes.yaml",
        "truth/labels/000000.png", "truth/labels/000001.png"}) {
    EXPECT_TRUE(fs::exists(path("seq/") + file)) << file;
  }
  EXPECT_EQ(pngSize(path("seq/truth/labels/000001.png")), std::make_pair(848, 480));
  std::istringstream poses(read(path("seq/poses.csv")));
  std::string line;
  int lines = 0;
  while (std::getline(poses, line)) ++lines;
  EXPECT_EQ(lines, 3);  // header + 2 frames
  // The folder is complete and readable: show draws it with its labels.
  const Result show = run("dataset show " + path("seq") + " --frame 1 --out " + path("seq.png"));
  ASSERT_EQ(show.exit_code, 0) << show.err;
  const auto [width, height] = pngSize(path("seq.png"));
  EXPECT_GT(width, 2 * 848);  // depth, colour bar and labels side by side
  EXPECT_GT(height, 480);     // and a title line
  for (const auto& entry : fs::directory_iterator(dir_)) {
    EXPECT_EQ(entry.path().filename().string().find(".partial-"), std::string::npos)
        << entry.path();
    EXPECT_EQ(entry.path().filename().string().find(".tmp-"), std::string::npos) << entry.path();
  }
}

TEST_F(DatasetCli, GenerateAlongAnOrbitAndAlongAPosesFile) {
  ASSERT_EQ(run("dataset generate --scene wall --out " + path("orbit") + " --frames 2 --path orbit")
                .exit_code,
            0);
  // The orbit's poses replayed from its poses.csv.
  const Result r = run("dataset generate --scene wall --out " + path("replay") + " --path " +
                       path("orbit/poses.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto numbers = [&](const std::string& file) {
    std::string text = read(file);
    text = text.substr(text.find('\n') + 1);
    std::replace(text.begin(), text.end(), ',', ' ');
    std::istringstream in(text);
    std::vector<double> values;
    for (double v; in >> v;) values.push_back(v);
    return values;
  };
  const auto replayed = numbers(path("replay/poses.csv")),
             original = numbers(path("orbit/poses.csv"));
  ASSERT_EQ(replayed.size(), 16u);
  ASSERT_EQ(replayed.size(), original.size());
  for (size_t i = 0; i < replayed.size(); ++i) EXPECT_NEAR(replayed[i], original[i], 1e-12) << i;
}

TEST_F(DatasetCli, ShowDrawsEveryInputType) {
  // A real organized capture.
  Result r =
      run("dataset show " + kSource + "/datasets/real/capture0002.pcd --out " + path("real.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GE(pngSize(path("real.png")).first, 640);
  // An unorganized ASCII PCD and an ASCII PLY, written by hand.
  std::ostringstream points;
  int n = 0;
  for (int i = -10; i <= 10; ++i) {
    for (int j = -8; j <= 8; ++j, ++n)
      points << 0.1 * i << " " << 0.1 * j << " " << 2.0 + 0.01 * i << "\n";
  }
  write(path("loose.pcd"),
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " +
            std::to_string(n) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(n) +
            "\nDATA ascii\n" + points.str());
  write(path("loose.ply"),
        "ply\nformat ascii 1.0\nelement vertex " + std::to_string(n) +
            "\nproperty float x\nproperty float y\nproperty float z\nend_header\n" + points.str());
  for (const char* input : {"loose.pcd", "loose.ply"}) {
    r = run("dataset show " + path(input) + " --out " + path(std::string(input) + ".png"));
    EXPECT_EQ(r.exit_code, 0) << input << ": " << r.err;
    EXPECT_EQ(pngSize(path(std::string(input) + ".png")), std::make_pair(640 + 90, 480 + 30))
        << input;
  }
  // A 16-bit PNG with intrinsics: a generated sequence's label image is one (values are ids, read
  // as depth).
  ASSERT_EQ(run("dataset generate --scene wall --out " + path("seq") + " --frames 1").exit_code, 0);
  r = run("dataset show " + path("seq/truth/labels/000000.png") + " --intrinsics " +
          path("seq/camera.yaml") + " --out " + path("png.png"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(pngSize(path("png.png")).first, 848 + 90);
}

TEST_F(DatasetCli, BadInputsExitTwoNamingTheFile) {
  expectBadInput("dataset show " + path("missing.pcd") + " --out " + path("x.png"),
                 path("missing.pcd"));
  write(path("corrupt.pcd"),
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 640\nHEIGHT 480\nDATA binary\n");
  expectBadInput("dataset show " + path("corrupt.pcd") + " --out " + path("x.png"),
                 path("corrupt.pcd"));
  write(path("corrupt.png"), "\x89PNG\r\n\x1a\nthis is no image");
  write(path("k.yaml"), "fx: 500\nfy: 500\ncx: 319.5\ncy: 239.5\ndepth_scale: 0.001\n");
  expectBadInput("dataset show " + path("corrupt.png") + " --intrinsics " + path("k.yaml") +
                     " --out " + path("x.png"),
                 path("corrupt.png"));
  // A valid 16-bit PNG but no intrinsics.
  ASSERT_EQ(run("dataset generate --scene wall --out " + path("seq") + " --frames 1").exit_code, 0);
  expectBadInput("dataset show " + path("seq/truth/labels/000000.png") + " --out " + path("x.png"),
                 path("seq/truth/labels/000000.png"));
  expectBadInput("dataset show " + path("seq") + " --frame 5 --out " + path("x.png"), path("seq"));
  expectBadInput("dataset generate --scene " + path("no_such_scene.yaml") + " --out " + path("out"),
                 path("no_such_scene.yaml"));
  expectBadInput("dataset generate --scene no_such_stored_scene --out " + path("out"),
                 "no_such_stored_scene");
  write(path("bad_camera.yaml"), read(kSource + "/config/d435.yaml") + "exposure_s: 0.01\n");
  expectBadInput(
      "dataset generate --scene wall --camera " + path("bad_camera.yaml") + " --out " + path("out"),
      path("bad_camera.yaml"));
  EXPECT_FALSE(fs::exists(path("x.png")));
  expectNothingNamed("out");
}

TEST_F(DatasetCli, AFailedGenerateLeavesNothingHalfWritten) {
  write(path("poses.csv"), "t,px,py,pz,qw,qx,qy,qz\n0,0,0,1,1,0,0,0\n0.1,0,0,1,1,0,0\n");
  expectBadInput(
      "dataset generate --scene wall --path " + path("poses.csv") + " --out " + path("out"),
      path("poses.csv"));
  expectNothingNamed("out");
  // An existing folder that is not a sequence is never overwritten.
  fs::create_directories(path("keep"));
  write(path("keep/notes.txt"), "mine");
  expectBadInput("dataset generate --scene wall --frames 1 --out " + path("keep"), path("keep"));
  EXPECT_EQ(read(path("keep/notes.txt")), "mine");
  // A show into a folder that does not exist fails without leaving a temporary file.
  ASSERT_EQ(run("dataset generate --scene wall --out " + path("seq") + " --frames 1").exit_code, 0);
  const Result r = run("dataset show " + path("seq") + " --out " + path("no/such/dir/x.png"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(path("no/such/dir/x.png")), std::string::npos) << r.err;
}

}  // namespace
