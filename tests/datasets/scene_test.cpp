// Scene loading: every stored scene loads and is physically consistent with the reference robot
// (feet on steel, base 0.12 m off the surface), malformed scenes fail with a message naming the
// file and key, and mutated scene texts never crash the loader.

#include "ferroclimb/datasets/scene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/datasets/scene_mesh.h"

namespace ferroclimb {
namespace {

namespace fs = std::filesystem;

constexpr double kBaseHeight_m =
    0.12;  // ROBOT.md: hip plane above the surface at the nominal stance
constexpr double kFootOffset_m = 0.31;  // ROBOT.md: feet on a 0.62 m square

fs::path scenesDir() { return fs::path(FERROCLIMB_SOURCE_DIR) / "datasets" / "scenes"; }

std::vector<fs::path> storedScenePaths() {
  std::vector<fs::path> paths;
  for (const auto& file : listSceneFiles(scenesDir().string())) paths.push_back(file);
  return paths;
}

std::string readText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

bool holdsMagnet(Material material) {
  return material == Material::kSteel || material == Material::kPaintedSteel ||
         material == Material::kStainless;
}

// Runs `body` and returns the InputError message it throws; fails the test if it throws nothing or
// something else.
template <class Body>
std::string inputErrorOf(Body body) {
  try {
    body();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw a non-InputError: " << e.what();
    return "";
  }
  ADD_FAILURE() << "did not throw";
  return "";
}

// A small valid scene that the malformed-input tests break one key at a time.
const char* const kValidScene = R"(format: 1
name: test_scene
description: a plate and a pipe
solids:
  - name: plate
    shape: box
    center: [0.0, 0.0, -0.01]
    size: [2.0, 2.0, 0.02]
    material: steel
    patches:
      - {center: [0.5, 0.0, 0.0], radius: 0.1, condition: rust}
  - name: pipe
    shape: cylinder
    center: [0.0, 1.5, 0.3]
    radius: 0.25
    length: 2.0
    rpy_deg: [0, 90, 0]
    material: painted_steel
stances:
  start:
    base_position: [0.0, 0.0, 0.12]
    base_rpy_deg: [0, 0, 0]
    feet:
      LF: [0.31, 0.31, 0.0]
      RF: [0.31, -0.31, 0.0]
      LH: [-0.31, 0.31, 0.0]
      RH: [-0.31, -0.31, 0.0]
goals:
  ahead:
    base_position: [0.8, 0.0, 0.12]
    base_normal: [0, 0, 2]
)";

std::string replaced(const std::string& from, const std::string& to) {
  std::string text = kValidScene;
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test bug: '" << from << "' not in the valid scene";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// Expects that parsing `text` fails naming the source, the key path and the problem.
void expectRejected(const std::string& text, const std::string& key, const std::string& problem) {
  const std::string message = inputErrorOf([&] { parseScene(text, "bad.yaml"); });
  EXPECT_EQ(message.rfind("bad.yaml: ", 0), 0u) << message;
  EXPECT_NE(message.find(key), std::string::npos) << "expected key '" << key << "' in: " << message;
  EXPECT_NE(message.find(problem), std::string::npos)
      << "expected '" << problem << "' in: " << message;
}

TEST(SceneLoader, ReadsEveryFieldOfAValidScene) {
  const Scene scene = parseScene(kValidScene, "valid.yaml");
  EXPECT_EQ(scene.format, 1);
  EXPECT_EQ(scene.name, "test_scene");
  EXPECT_EQ(scene.description, "a plate and a pipe");
  EXPECT_EQ(scene.source_file, "valid.yaml");
  EXPECT_TRUE(scene.gravity_world.isApprox(Eigen::Vector3d(0, 0, -9.81)));
  ASSERT_EQ(scene.solids.size(), 2u);
  const Solid& plate = scene.solids[0];
  EXPECT_EQ(plate.shape, SolidShape::kBox);
  EXPECT_TRUE(plate.size_m.isApprox(Eigen::Vector3d(2.0, 2.0, 0.02)));
  EXPECT_TRUE(plate.T_world_solid.translation().isApprox(Eigen::Vector3d(0, 0, -0.01)));
  EXPECT_TRUE(plate.T_world_solid.linear().isApprox(Eigen::Matrix3d::Identity()));
  ASSERT_EQ(plate.patches.size(), 1u);
  EXPECT_EQ(plate.patches[0].condition, Condition::kRust);
  EXPECT_DOUBLE_EQ(plate.patches[0].radius_m, 0.1);
  const Solid& pipe = scene.solids[1];
  EXPECT_EQ(pipe.shape, SolidShape::kCylinder);
  EXPECT_DOUBLE_EQ(pipe.radius_m, 0.25);
  EXPECT_DOUBLE_EQ(pipe.length_m, 2.0);
  EXPECT_EQ(pipe.material, Material::kPaintedSteel);
  // Pitch 90 deg turns the cylinder's local z axis onto world +x.
  EXPECT_TRUE((pipe.T_world_solid.linear() * Eigen::Vector3d::UnitZ())
                  .isApprox(Eigen::Vector3d::UnitX(), 1e-12));
  ASSERT_EQ(scene.stances.size(), 1u);
  ASSERT_TRUE(scene.stances[0].feet_world.has_value());
  EXPECT_TRUE(
      (*scene.stances[0].feet_world)[index(Leg::kRH)].isApprox(Eigen::Vector3d(-0.31, -0.31, 0.0)));
  ASSERT_EQ(scene.goals.size(), 1u);
  EXPECT_TRUE(scene.goals[0].base_normal_world.isApprox(Eigen::Vector3d::UnitZ()))
      << "the goal normal is normalised on load";
  EXPECT_DOUBLE_EQ(scene.goals[0].tolerance_m, 0.10);
  EXPECT_EQ(scene.findStance("start"), &scene.stances[0]);
  EXPECT_EQ(scene.findStance("nowhere"), nullptr);
  EXPECT_EQ(scene.findGoal("ahead"), &scene.goals[0]);
  EXPECT_EQ(scene.findGoal("start"), nullptr);
}

TEST(SceneLoader, RollPitchYawIsRzRyRx) {
  // R = Rz(90) Ry(0) Rx(90): local y -> (Rx) z -> (Rz) z; local z -> (Rx) -y -> (Rz) +x.
  const Scene scene = parseScene(replaced("rpy_deg: [0, 90, 0]", "rpy_deg: [90, 0, 90]"), "s");
  const Eigen::Matrix3d R_world_pipe = scene.solids[1].T_world_solid.linear();
  EXPECT_TRUE((R_world_pipe * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
  EXPECT_TRUE((R_world_pipe * Eigen::Vector3d::UnitZ()).isApprox(Eigen::Vector3d::UnitX(), 1e-12));
  // Stance orientation uses the same convention: pitch -90 points the body's z axis along world -x.
  const Scene wall =
      parseScene(replaced("base_rpy_deg: [0, 0, 0]", "base_rpy_deg: [0, -90, 0]"), "s");
  EXPECT_TRUE((wall.stances[0].R_world_base * Eigen::Vector3d::UnitZ())
                  .isApprox(-Eigen::Vector3d::UnitX(), 1e-12));
}

TEST(SceneLoader, OptionalKeysTakeTheirDefaults) {
  std::string text = replaced(
      "    patches:\n      - {center: [0.5, 0.0, 0.0], radius: 0.1, condition: rust}\n", "");
  const size_t feet = text.find("    feet:");
  text.erase(feet, text.find("goals:") - feet);
  const Scene scene = parseScene(text, "s");
  EXPECT_TRUE(scene.solids[0].patches.empty());
  EXPECT_FALSE(scene.stances[0].feet_world.has_value());
  const Scene with_gravity =
      parseScene(replaced("solids:", "gravity: [0, 0, -1.62]\nsolids:"), "s");
  EXPECT_TRUE(with_gravity.gravity_world.isApprox(Eigen::Vector3d(0, 0, -1.62)));
}

TEST(SceneLoader, RejectsAnUnknownKeyAnywhere) {
  expectRejected(replaced("    material: steel\n", "    material: steel\n    colour: red\n"),
                 "solids[0].colour", "unknown key");
  expectRejected(replaced("format: 1\n", "format: 1\nauthor: me\n"), "author", "unknown key");
  expectRejected(replaced("radius: 0.1, condition", "radius: 0.1, depth: 2, condition"),
                 "solids[0].patches[0].depth", "unknown key");
  expectRejected(replaced("    base_normal:", "    base_normals: [0, 0, 1]\n    base_normal:"),
                 "goals.ahead.base_normals", "unknown key");
  expectRejected(replaced("      RH:", "      XX: [0, 0, 0]\n      RH:"), "stances.start.feet.XX",
                 "unknown key");
}

TEST(SceneLoader, RejectsMissingRequiredKeys) {
  expectRejected(replaced("    size: [2.0, 2.0, 0.02]\n", ""), "solids[0].size", "missing");
  expectRejected(replaced("    length: 2.0\n", ""), "solids[1].length", "missing");
  expectRejected(replaced("description: a plate and a pipe\n", ""), "description", "missing");
  expectRejected(replaced("name: test_scene\n", ""), "name", "missing");
  expectRejected(replaced("    base_rpy_deg: [0, 0, 0]\n", ""), "stances.start.base_rpy_deg",
                 "missing");
  expectRejected(replaced("      RH: [-0.31, -0.31, 0.0]\n", ""), "stances.start.feet.RH",
                 "missing");
  expectRejected(replaced("    material: steel\n", ""), "solids[0].material", "missing");
}

TEST(SceneLoader, RejectsNonPositiveSizes) {
  expectRejected(replaced("radius: 0.25", "radius: -0.25"), "solids[1].radius", "> 0");
  expectRejected(replaced("length: 2.0", "length: 0"), "solids[1].length", "> 0");
  expectRejected(replaced("size: [2.0, 2.0, 0.02]", "size: [2.0, 0.0, 0.02]"), "solids[0].size",
                 "element 1 must be > 0");
  expectRejected(replaced("radius: 0.1, condition", "radius: -0.1, condition"),
                 "solids[0].patches[0].radius", "> 0");
  expectRejected(replaced("    base_normal: [0, 0, 2]\n",
                          "    base_normal: [0, 0, 2]\n    tolerance_m: -0.1\n"),
                 "goals.ahead.tolerance_m", "> 0");
}

TEST(SceneLoader, RejectsShapeKeysOfTheOtherShape) {
  expectRejected(
      replaced("    size: [2.0, 2.0, 0.02]\n", "    size: [2.0, 2.0, 0.02]\n    radius: 1\n"),
      "solids[0].radius", "box has no radius");
  expectRejected(replaced("    length: 2.0\n", "    length: 2.0\n    size: [1, 1, 1]\n"),
                 "solids[1].size", "cylinder has no size");
  expectRejected(replaced("shape: cylinder", "shape: sphere"), "solids[1].shape",
                 "expected box|cylinder");
}

TEST(SceneLoader, RejectsUnknownMaterialAndConditionListingTheAllowedOnes) {
  expectRejected(replaced("material: steel", "material: gold"), "solids[0].material",
                 "unknown material 'gold' (expected one of steel, painted_steel, stainless, "
                 "aluminium, concrete, wood)");
  expectRejected(replaced("condition: rust", "condition: moss"), "solids[0].patches[0].condition",
                 "unknown condition 'moss' (expected one of rust, paint, dirt, crack, weld_seam)");
}

TEST(SceneLoader, RejectsWrongTypes) {
  expectRejected(replaced("radius: 0.25", "radius: wide"), "solids[1].radius", "must be a number");
  expectRejected(replaced("size: [2.0, 2.0, 0.02]", "size: [2.0, 2.0]"), "solids[0].size",
                 "must have 3 numbers");
  expectRejected(replaced("size: [2.0, 2.0, 0.02]", "size: big"), "solids[0].size",
                 "must be a list of numbers");
  expectRejected(replaced("format: 1", "format: one"), "format", "must be an integer");
  expectRejected(replaced("base_position: [0.0, 0.0, 0.12]", "base_position: [0.0, x, 0.12]"),
                 "stances.start.base_position", "element 1 must be a number");
  expectRejected(replaced("solids:\n", "solids: 3\nold_solids:\n"), "solids", "must be a list");
  expectRejected(replaced("description: a plate and a pipe", "description: [a, b]"), "description",
                 "must be a text value");
}

TEST(SceneLoader, RejectsOtherFormatVersions) {
  expectRejected(replaced("format: 1", "format: 2"), "format", "unsupported format version 2");
  expectRejected(replaced("format: 1\n", ""), "format", "missing");
}

TEST(SceneLoader, RejectsDuplicateNames) {
  expectRejected(replaced("  - name: pipe", "  - name: plate"), "solids[1].name",
                 "duplicate solid name 'plate'");
  expectRejected(replaced("goals:",
                          "  start:\n    base_position: [0, 0, 0.12]\n    "
                          "base_rpy_deg: [0, 0, 0]\ngoals:"),
                 "stances.start", "duplicate stance name");
  expectRejected(std::string(kValidScene) +
                     "  ahead:\n    base_position: [0, 0, 0.12]\n    base_normal: [0, 0, 1]\n",
                 "goals.ahead", "duplicate goal name");
  expectRejected(replaced("format: 1\n", "format: 1\nname: again\n"), "name", "twice");
}

TEST(SceneLoader, RejectsOtherInvalidValues) {
  expectRejected(replaced("base_normal: [0, 0, 2]", "base_normal: [0, 0, 0]"),
                 "goals.ahead.base_normal", "zero vector");
  expectRejected(replaced("description: a plate and a pipe", "description: |\n  two\n  lines"),
                 "description", "one line");
  expectRejected(
      replaced("center: [0.5, 0.0, 0.0], radius: 0.1", "center: [0.5, 0.0, 0.5], radius: 0.1"),
      "solids[0].patches[0].center", "covers nothing");
  std::string no_stances = kValidScene;
  no_stances.erase(no_stances.find("stances:"),
                   no_stances.find("goals:") - no_stances.find("stances:"));
  expectRejected(no_stances, "stances", "missing");
  expectRejected(replaced("solids:\n", "solids: []\nunused:\n"), "solids", "at least one solid");
  const std::string message = inputErrorOf([] { parseScene("- a\n- b\n", "list.yaml"); });
  EXPECT_NE(message.find("list.yaml"), std::string::npos) << message;
  const std::string syntax = inputErrorOf([] { parseScene("format: [1\n", "broken.yaml"); });
  EXPECT_NE(syntax.find("broken.yaml: not valid YAML"), std::string::npos) << syntax;
}

TEST(SceneLoader, NamesTheMissingFile) {
  const std::string path = (scenesDir() / "no_such_scene.yaml").string();
  const std::string message = inputErrorOf([&] { loadScene(path); });
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("cannot open"), std::string::npos) << message;
}

// Random edits of real scene texts (deleted characters, swapped and duplicated lines, changed
// digits, stray YAML punctuation) must each either load or fail as bad input; anything else is a
// crash a user could trigger.
TEST(SceneLoader, MutatedScenesEitherLoadOrThrowInputError) {
  std::mt19937 rng(20240611);
  const std::string punctuation = ":-[]{},#&*!|>'\" \n\t";
  int loaded = 0;
  int rejected = 0;
  const auto paths = storedScenePaths();
  ASSERT_FALSE(paths.empty());
  for (const auto& path : paths) {
    const std::string original = readText(path);
    for (int trial = 0; trial < 300; ++trial) {
      std::string text = original;
      const int edits = 1 + static_cast<int>(rng() % 3);
      for (int e = 0; e < edits && !text.empty(); ++e) {
        const size_t at = rng() % text.size();
        switch (rng() % 5) {
          case 0:  // delete a short run of characters
            text.erase(at, 1 + rng() % 4);
            break;
          case 1: {  // swap two lines
            std::vector<std::string> lines;
            std::stringstream in(text);
            for (std::string line; std::getline(in, line);) lines.push_back(line);
            std::swap(lines[rng() % lines.size()], lines[rng() % lines.size()]);
            text.clear();
            for (const auto& line : lines) text += line + "\n";
            break;
          }
          case 2: {  // change a digit
            const size_t digit = text.find_first_of("0123456789", at);
            if (digit != std::string::npos) text[digit] = static_cast<char>('0' + rng() % 10);
            break;
          }
          case 3:  // insert YAML punctuation
            text.insert(at, 1, punctuation[rng() % punctuation.size()]);
            break;
          default: {  // duplicate the line containing `at`
            const size_t begin =
                text.rfind('\n', at) == std::string::npos ? 0 : text.rfind('\n', at) + 1;
            const size_t end = text.find('\n', at);
            const std::string line =
                text.substr(begin, end == std::string::npos ? end : end - begin + 1);
            text.insert(begin, line);
            break;
          }
        }
      }
      try {
        const Scene scene = parseScene(text, path.filename().string());
        // What loads must also mesh and answer queries.
        const SceneMesh mesh(scene, 16);
        mesh.castRay(scene.stances.front().base_position_world, -Eigen::Vector3d::UnitZ(), 10.0);
        ++loaded;
      } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()).rfind(path.filename().string() + ": ", 0), 0u) << e.what();
        ++rejected;
      } catch (const std::exception& e) {
        ADD_FAILURE() << "mutation of " << path.filename() << " threw " << e.what() << "\n" << text;
      }
    }
  }
  // Both outcomes must occur, or the mutations are too weak (or too strong) to test anything.
  EXPECT_GT(loaded, 100);
  EXPECT_GT(rejected, 100);
}

// ---- The stored scenes.

TEST(StoredScenes, AllExpectedScenesArePresent) {
  std::set<std::string> names;
  for (const auto& path : storedScenePaths()) names.insert(path.stem().string());
  for (const char* expected :
       {"flat_ground", "wall", "ceiling", "ground_to_wall", "wall_to_ceiling", "ceiling_to_wall",
        "wall_to_ground", "i_beam", "ship_hull_ribs", "non_steel_gap", "rusty_patches", "tank"}) {
    EXPECT_TRUE(names.count(expected)) << "missing datasets/scenes/" << expected << ".yaml";
  }
}

TEST(StoredScenes, EveryStoredSceneLoads) {
  for (const auto& path : storedScenePaths()) {
    SCOPED_TRACE(path.string());
    Scene scene;
    ASSERT_NO_THROW(scene = loadScene(path.string()));
    EXPECT_EQ(scene.name, path.stem().string());
    EXPECT_EQ(scene.source_file, path.string());
    EXPECT_FALSE(scene.description.empty());
    EXPECT_FALSE(scene.stances.empty());
    EXPECT_FALSE(scene.goals.empty());
    for (const auto& stance : scene.stances)
      EXPECT_TRUE(stance.feet_world.has_value()) << stance.name;
  }
}

TEST(StoredScenes, StanceFeetLieOnSteelAtTheNominalStance) {
  for (const auto& path : storedScenePaths()) {
    const Scene scene = loadScene(path.string());
    const SceneMesh mesh(scene);
    for (const auto& stance : scene.stances) {
      SCOPED_TRACE(scene.name + "/" + stance.name);
      ASSERT_TRUE(stance.feet_world.has_value());
      const Eigen::Matrix3d R_world_base = stance.R_world_base.toRotationMatrix();
      const Eigen::Vector3d z_base_world = R_world_base.col(2);
      for (Leg leg : kAllLegs) {
        const Eigen::Vector3d& p_world_foot = (*stance.feet_world)[index(leg)];
        EXPECT_LT(mesh.distance(p_world_foot), 1e-3) << toString(leg) << " is off the surface";
        const SurfacePoint surface = mesh.closestPoint(p_world_foot);
        EXPECT_TRUE(holdsMagnet(surface.material))
            << toString(leg) << " stands on " << toString(surface.material);
        // Curved surfaces tilt the foot (4.4 deg on the 4 m tank); the ankle allows 45 deg, planes
        // allow none.
        EXPECT_GT(surface.normal_world.dot(z_base_world), std::cos(10.0 * M_PI / 180.0))
            << toString(leg) << ": the surface under the foot does not face the body";
        // The feet of the nominal stance: (+-0.31, +-0.31) in base x, y with LF front-left.
        const Eigen::Vector3d p_base_foot =
            R_world_base.transpose() * (p_world_foot - stance.base_position_world);
        const double sx = (leg == Leg::kLF || leg == Leg::kRF) ? 1.0 : -1.0;
        const double sy = (leg == Leg::kLF || leg == Leg::kLH) ? 1.0 : -1.0;
        EXPECT_NEAR(p_base_foot.x(), sx * kFootOffset_m, 5e-3) << toString(leg);
        EXPECT_NEAR(p_base_foot.y(), sy * kFootOffset_m, 5e-3) << toString(leg);
      }
    }
  }
}

TEST(StoredScenes, StanceBaseIs12cmOffTheSurfaceAlongItsZAxis) {
  for (const auto& path : storedScenePaths()) {
    const Scene scene = loadScene(path.string());
    const SceneMesh mesh(scene);
    for (const auto& stance : scene.stances) {
      SCOPED_TRACE(scene.name + "/" + stance.name);
      const Eigen::Vector3d z_base_world = stance.R_world_base * Eigen::Vector3d::UnitZ();
      const auto hit = mesh.castRay(stance.base_position_world, -z_base_world, 1.0);
      ASSERT_TRUE(hit.has_value()) << "nothing below the base";
      EXPECT_NEAR(hit->distance_m, kBaseHeight_m, 1e-3);
      EXPECT_GT(hit->surface.normal_world.dot(z_base_world), std::cos(1.0 * M_PI / 180.0));
      EXPECT_TRUE(holdsMagnet(hit->surface.material));
      EXPECT_FALSE(mesh.inside(stance.base_position_world));
    }
  }
}

TEST(StoredScenes, GoalsLie12cmOffASteelSurfaceFacingTheirNormal) {
  for (const auto& path : storedScenePaths()) {
    const Scene scene = loadScene(path.string());
    const SceneMesh mesh(scene);
    for (const auto& goal : scene.goals) {
      SCOPED_TRACE(scene.name + "/" + goal.name);
      EXPECT_NEAR(goal.base_normal_world.norm(), 1.0, 1e-12);
      const auto hit = mesh.castRay(goal.base_position_world, -goal.base_normal_world, 1.0);
      ASSERT_TRUE(hit.has_value()) << "nothing below the goal";
      EXPECT_NEAR(hit->distance_m, kBaseHeight_m, 1e-3);
      EXPECT_GT(hit->surface.normal_world.dot(goal.base_normal_world),
                std::cos(1.0 * M_PI / 180.0));
      EXPECT_TRUE(holdsMagnet(hit->surface.material));
      // Room for the nominal stance around the goal, heading on from the start: all four feet land
      // on magnetic steel.
      const Eigen::Vector3d n = goal.base_normal_world;
      Eigen::Vector3d u = goal.base_position_world - scene.stances.front().base_position_world;
      u -= n * n.dot(u);
      u = u.norm() > 1e-6 ? u.normalized() : n.unitOrthogonal();
      const Eigen::Vector3d v = n.cross(u);
      for (double su : {-1.0, 1.0}) {
        for (double sv : {-1.0, 1.0}) {
          const Eigen::Vector3d above_foot =
              goal.base_position_world + kFootOffset_m * (su * u + sv * v);
          const auto foot = mesh.castRay(above_foot, -n, 0.3);
          ASSERT_TRUE(foot.has_value());
          EXPECT_TRUE(holdsMagnet(foot->surface.material));
        }
      }
    }
  }
}

double farthestGoal_m(const Scene& scene) {
  double farthest = 0.0;
  for (const auto& goal : scene.goals) {
    farthest = std::max(
        farthest, (goal.base_position_world - scene.stances.front().base_position_world).norm());
  }
  return farthest;
}

TEST(StoredScenes, StraightWalkGoalsNeedAMinuteAtThePublishedSpeeds) {
  // ROBOT.md MPC speeds: ground 0.15 m/s, wall 0.033 m/s, ceiling 0.058 m/s.
  EXPECT_GE(farthestGoal_m(loadScene((scenesDir() / "flat_ground.yaml").string())), 60 * 0.15);
  EXPECT_GE(farthestGoal_m(loadScene((scenesDir() / "wall.yaml").string())), 60 * 0.033);
  EXPECT_GE(farthestGoal_m(loadScene((scenesDir() / "ceiling.yaml").string())), 60 * 0.058);
}

TEST(StoredScenes, CornerScenesEndOnThePerpendicularSurfaceNearTheEdge) {
  for (const char* name :
       {"ground_to_wall", "wall_to_ceiling", "ceiling_to_wall", "wall_to_ground"}) {
    SCOPED_TRACE(name);
    const Scene scene = loadScene((scenesDir() / (std::string(name) + ".yaml")).string());
    const SceneMesh mesh(scene);
    const SceneStance& start = scene.stances.front();
    const SceneGoal& goal = scene.goals.front();
    const Eigen::Vector3d n_start = start.R_world_base * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(n_start.dot(goal.base_normal_world), 0.0, 1e-9) << "not a 90 deg transition";
    // Concave: from the start, the goal lies on the side the start surface faces. The distance of
    // each from the other's surface plane is how far before / past the edge it is (plus the 0.12 m
    // base height).
    const Eigen::Vector3d p_start_surface =
        mesh.castRay(start.base_position_world, -n_start, 1.0)->surface.point_world;
    const Eigen::Vector3d p_goal_surface =
        mesh.castRay(goal.base_position_world, -goal.base_normal_world, 1.0)->surface.point_world;
    const double start_before_edge = goal.base_normal_world.dot(p_start_surface - p_goal_surface);
    const double goal_past_edge = n_start.dot(p_goal_surface - p_start_surface);
    EXPECT_GE(start_before_edge, 0.5);
    EXPECT_LE(start_before_edge, 0.8);
    EXPECT_GE(goal_past_edge, 0.4);
    EXPECT_LE(goal_past_edge, 0.6);
  }
}

// Longest stretch without magnetic steel under the straight line from the start to a goal, sampled
// every 5 mm.
double longestNonMagneticRun_m(const SceneMesh& mesh, const SceneStance& start,
                               const SceneGoal& goal) {
  const Eigen::Vector3d a = start.base_position_world;
  const Eigen::Vector3d b = goal.base_position_world;
  const int samples = static_cast<int>((b - a).norm() / 0.005);
  double longest = 0.0;
  double run = 0.0;
  for (int i = 0; i <= samples; ++i) {
    const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(i) / samples);
    const auto hit = mesh.castRay(p, -goal.base_normal_world, 0.5);
    const bool magnetic = hit && holdsMagnet(hit->surface.material);
    run = magnetic ? 0.0 : run + (b - a).norm() / samples;
    longest = std::max(longest, run);
  }
  return longest;
}

TEST(StoredScenes, NonSteelGapHasAReachableGoalAndOneBeyondAStepTooWide) {
  const Scene scene = loadScene((scenesDir() / "non_steel_gap.yaml").string());
  const SceneMesh mesh(scene);
  const SceneStance& start = scene.stances.front();
  ASSERT_NE(scene.findGoal("across_wood"), nullptr);
  ASSERT_NE(scene.findGoal("across_aluminium"), nullptr);
  const double narrow = longestNonMagneticRun_m(mesh, start, *scene.findGoal("across_wood"));
  const double wide = longestNonMagneticRun_m(mesh, start, *scene.findGoal("across_aluminium"));
  // A step is about 0.3 m: a strip needs the step plus the magnet's diameter to be crossed.
  EXPECT_GT(narrow, 0.05);
  EXPECT_LT(narrow, 0.2);
  EXPECT_GT(wide, 0.35);
}

TEST(StoredScenes, RustyPatchesLieOnTheClimbingPath) {
  const Scene scene = loadScene((scenesDir() / "rusty_patches.yaml").string());
  const SceneMesh mesh(scene);
  const Eigen::Vector3d a = scene.stances.front().base_position_world;
  const Eigen::Vector3d b = scene.goals.front().base_position_world;
  int on_patch = 0;
  for (int i = 0; i <= 100; ++i) {
    const auto hit =
        mesh.castRay(a + (b - a) * (i / 100.0), -scene.goals.front().base_normal_world, 0.5);
    ASSERT_TRUE(hit.has_value());
    if (hit->surface.condition) ++on_patch;
  }
  EXPECT_GT(on_patch, 10);
  EXPECT_LT(on_patch, 90) << "clean steel must remain between the patches";
}

// Penetration depth of two boxes by the separating-axis test: the smallest overlap of their
// projections over the 15 candidate axes (<= 0 when they are apart or only touch).
double boxPenetration_m(const Solid& a, const Solid& b) {
  const Eigen::Matrix3d Ra = a.T_world_solid.linear();
  const Eigen::Matrix3d Rb = b.T_world_solid.linear();
  const Eigen::Vector3d d = b.T_world_solid.translation() - a.T_world_solid.translation();
  std::vector<Eigen::Vector3d> axes;
  for (int i = 0; i < 3; ++i) {
    axes.push_back(Ra.col(i));
    axes.push_back(Rb.col(i));
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d cross = Ra.col(i).cross(Rb.col(j));
      if (cross.norm() > 1e-9) axes.push_back(cross.normalized());
    }
  }
  double penetration = std::numeric_limits<double>::infinity();
  for (const auto& axis : axes) {
    double reach = 0.0;
    for (int k = 0; k < 3; ++k) {
      reach += std::abs(axis.dot(Ra.col(k))) * a.size_m[k] / 2.0 +
               std::abs(axis.dot(Rb.col(k))) * b.size_m[k] / 2.0;
    }
    penetration = std::min(penetration, reach - std::abs(axis.dot(d)));
  }
  return penetration;
}

TEST(StoredScenes, SolidsDoNotInterpenetrate) {
  // Solids may touch (a wall standing on a floor) but not overlap, or faces inside another solid
  // would count as surface. Box pairs: exact separating-axis test. Pairs with a cylinder: no vertex
  // of one, moved 1 mm into its own solid, lies inside the other.
  for (const auto& path : storedScenePaths()) {
    const Scene scene = loadScene(path.string());
    SCOPED_TRACE(scene.name);
    for (size_t i = 0; i < scene.solids.size(); ++i) {
      for (size_t j = i + 1; j < scene.solids.size(); ++j) {
        const Solid& a = scene.solids[i];
        const Solid& b = scene.solids[j];
        if (a.shape == SolidShape::kBox && b.shape == SolidShape::kBox) {
          EXPECT_LT(boxPenetration_m(a, b), 1e-6) << a.name << " overlaps " << b.name;
          continue;
        }
        for (const auto& [one, other] : {std::make_pair(&a, &b), std::make_pair(&b, &a)}) {
          Scene single = scene;
          single.solids = {*one};
          Scene rest = scene;
          rest.solids = {*other};
          const SceneMesh one_mesh(single, 32);
          const SceneMesh other_mesh(rest, 32);
          const Eigen::Vector3d c_world = one->T_world_solid.translation();
          for (const auto& p_world : one_mesh.vertices()) {
            const Eigen::Vector3d probe = p_world + (c_world - p_world).normalized() * 1e-3;
            EXPECT_FALSE(other_mesh.inside(probe))
                << one->name << " overlaps " << other->name << " at " << p_world.transpose();
          }
        }
      }
    }
  }
}

TEST(StoredScenes, SeparatingAxisTestSeesOverlapsAndTouches) {
  // The overlap check above must itself work: two crossing plates overlap, a wall standing on a
  // floor does not.
  const Scene scene = parseScene(R"(format: 1
name: t
description: crossing plates
solids:
  - {name: a, shape: box, center: [0, 0, 0], size: [2, 0.02, 1], material: steel}
  - {name: b, shape: box, center: [0, 0, 0], size: [0.02, 2, 1], rpy_deg: [0, 0, 20], material: steel}
  - {name: floor, shape: box, center: [0, 0, -0.51], size: [3, 3, 0.02], material: steel}
stances:
  s: {base_position: [0, 0, 1], base_rpy_deg: [0, 0, 0]}
)",
                                 "t");
  EXPECT_GT(boxPenetration_m(scene.solids[0], scene.solids[1]), 0.01);
  EXPECT_LT(boxPenetration_m(scene.solids[0], scene.solids[2]), 1e-9);
}

}  // namespace
}  // namespace ferroclimb
