#include "ferroclimb/core/yaml_reader.h"

#include <gtest/gtest.h>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(YamlObject, ReadsValuesAndNamesTheirPathInErrors) {
  const YamlObject root = YamlObject::parse("a: 1.5\nb: {c: [1, 2, 3], d: text}\n", "test.yaml");
  EXPECT_DOUBLE_EQ(root.getDouble("a"), 1.5);
  const YamlObject b = root.getObject("b");
  EXPECT_EQ(b.getVector3("c"), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(b.getString("d"), "text");
  EXPECT_EQ(errorOf([&] { b.getDouble("d"); }), "test.yaml: b.d: must be a number, got 'text'");
  EXPECT_EQ(errorOf([&] { b.getDouble("e"); }), "test.yaml: b.e: missing");
  EXPECT_EQ(errorOf([&] { b.getDoubles("c", 2); }), "test.yaml: b.c: must have 2 numbers, got 3");
}

TEST(YamlObject, FinishRejectsKeysNoOneRead) {
  const YamlObject root = YamlObject::parse("a: 1\nbogus: 2\n", "x.yaml");
  root.getInt("a");
  EXPECT_EQ(errorOf([&] { root.finish(); }), "x.yaml: bogus: unknown key");
}

TEST(YamlObject, RejectsNonFiniteAndOutOfRangeNumbers) {
  const YamlObject root = YamlObject::parse("a: .nan\nb: -1\nc: [1, .inf]\n", "x.yaml");
  EXPECT_NE(errorOf([&] { root.getDouble("a"); }).find("finite"), std::string::npos);
  EXPECT_EQ(errorOf([&] { root.getPositive("b"); }), "x.yaml: b: must be > 0, got -1");
  EXPECT_NE(errorOf([&] { root.getDoubles("c"); }).find("element 1"), std::string::npos);
}

TEST(YamlObject, RejectsMalformedTextAndNonMappings) {
  EXPECT_NE(
      errorOf([] { YamlObject::parse("a: [1, 2\n", "bad.yaml"); }).find("bad.yaml: not valid YAML"),
      std::string::npos);
  EXPECT_NE(errorOf([] { YamlObject::parse("- 1\n- 2\n", "list.yaml"); }).find("list.yaml"),
            std::string::npos);
  EXPECT_NE(errorOf([] { YamlObject::loadFile("/no/such/file.yaml"); }).find("cannot open"),
            std::string::npos);
}

TEST(YamlObject, RejectsKeysThatAreNotNames) {
  const YamlObject root = YamlObject::parse("? [a, b]\n: 1\nm: {? {x: 1} : 2}\n", "k.yaml");
  EXPECT_EQ(errorOf([&] { root.keys(); }), "k.yaml: top level: keys must be plain names");
  EXPECT_EQ(errorOf([&] { root.finish(); }), "k.yaml: top level: keys must be plain names");
  EXPECT_EQ(errorOf([&] { root.getObjectMap("m"); }), "k.yaml: m: keys must be plain names");
}

TEST(YamlObject, ChoicesListTheAllowedValues) {
  const YamlObject root = YamlObject::parse("shape: sphere\n", "s.yaml");
  EXPECT_EQ(errorOf([&] {
              root.getChoice("shape", {"box", "cylinder"});
            }),
            "s.yaml: shape: unknown value 'sphere' (expected box|cylinder)");
}

TEST(YamlObject, ListsAndMapsKeepFileOrderAndPaths) {
  const YamlObject root =
      YamlObject::parse("l: [{x: 1}, {x: oops}]\nm: {b: {y: 1}, a: {y: 2}}\n", "f.yaml");
  const auto list = root.getObjectList("l");
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(errorOf([&] { list[1].getInt("x"); }),
            "f.yaml: l[1].x: must be an integer, got 'oops'");
  const auto map = root.getObjectMap("m");
  ASSERT_EQ(map.size(), 2u);
  EXPECT_EQ(map[0].first, "b");
  EXPECT_EQ(map[1].first, "a");
  EXPECT_EQ(map[1].second.where("y"), "m.a.y");
}

}  // namespace
}  // namespace ferroclimb
