// Malformed scene files given to the program: each exits 2 with one line naming the file and the
// problem.

#include <regex>

#include "common/program_test.h"

namespace ferroclimb::test {
namespace {

class SceneCli : public ProgramTest {
 protected:
  /// The stored wall scene with `pattern` replaced by `replacement`, written as NAME.yaml in the
  /// test folder.
  std::string brokenScene(const std::string& name, const std::string& pattern,
                          const std::string& replacement) {
    const std::string original = read(kSource + "/datasets/scenes/wall.yaml");
    const std::string text = std::regex_replace(original, std::regex(pattern), replacement,
                                                std::regex_constants::format_first_only);
    EXPECT_NE(text, original) << pattern;
    const std::string file = path(name + ".yaml");
    write(file, text);
    return file;
  }

  void expectRejected(const std::string& file, const std::string& problem) {
    const Result r = run("dataset generate --scene " + file + " --frames 1 --out " + path("out"));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(problem), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    expectNothingNamed("out");
  }
};

TEST_F(SceneCli, UnknownKeyExitsTwo) {
  expectRejected(brokenScene("unknown_key", "material: steel", "material: steel\n    colour: grey"),
                 "colour: unknown key");
}

TEST_F(SceneCli, MissingSizeExitsTwo) {
  expectRejected(brokenScene("missing_size", "\\n    size: \\[[^\\]]*\\]", ""), "size");
}

TEST_F(SceneCli, NegativeRadiusExitsTwo) {
  // Turn the first box into a cylinder of negative radius.
  expectRejected(brokenScene("negative_radius",
                             "shape: box\\n(\\s*)center: (\\[[^\\]]*\\])\\n\\s*size: \\[[^\\]]*\\]",
                             "shape: cylinder\n$1center: $2\n$1radius: -0.5\n$1length: 2.0"),
                 "radius");
}

TEST_F(SceneCli, UnknownMaterialExitsTwo) {
  expectRejected(brokenScene("unknown_material", "material: steel", "material: titanium"),
                 "titanium");
}

TEST_F(SceneCli, NotYamlExitsTwo) {
  write(path("garbage.yaml"), "solids: [unterminated\n");
  expectRejected(path("garbage.yaml"), "not valid YAML");
}

}  // namespace
}  // namespace ferroclimb::test
