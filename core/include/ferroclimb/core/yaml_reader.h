#pragma once
// Strict reading of YAML configuration and scene files. A YamlObject is one mapping of a file;
// every getter records the key it read, and finish() rejects any key that was never read, so a
// misspelt key is an error, never a silent default. Every error is an InputError whose message
// reads "FILE: PATH.TO.KEY: what is wrong".

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace YAML {
class Node;
}

namespace ferroclimb {

class YamlObject {
 public:
  /// Parses a file whose top level is a mapping. Throws InputError if it is missing, unreadable or
  /// not YAML.
  static YamlObject loadFile(const std::string& path);
  /// Parses text; `source` names it in error messages.
  static YamlObject parse(const std::string& text, const std::string& source);

  YamlObject(const YAML::Node& node, std::string source, std::string path);
  YamlObject(const YamlObject& other);
  YamlObject& operator=(const YamlObject& other);
  ~YamlObject();

  bool has(const std::string& key) const;
  std::vector<std::string> keys() const;

  double getDouble(const std::string& key) const;
  double getDouble(const std::string& key, double fallback) const;
  /// A number that must be > 0 (or >= 0 if `allow_zero`).
  double getPositive(const std::string& key, bool allow_zero = false) const;
  double getPositive(const std::string& key, double fallback, bool allow_zero = false) const;
  int getInt(const std::string& key) const;
  int getInt(const std::string& key, int fallback) const;
  bool getBool(const std::string& key) const;
  bool getBool(const std::string& key, bool fallback) const;
  std::string getString(const std::string& key) const;
  std::string getString(const std::string& key, const std::string& fallback) const;
  /// One of `allowed`; the error lists them.
  std::string getChoice(const std::string& key, const std::vector<std::string>& allowed) const;
  std::vector<double> getDoubles(const std::string& key,
                                 std::optional<size_t> size = std::nullopt) const;
  Eigen::Vector3d getVector3(const std::string& key) const;
  Eigen::Vector3d getVector3(const std::string& key, const Eigen::Vector3d& fallback) const;
  Eigen::Vector2d getVector2(const std::string& key) const;

  YamlObject getObject(const std::string& key) const;
  /// A sequence of mappings.
  std::vector<YamlObject> getObjectList(const std::string& key) const;
  /// A mapping of mappings, in file order: (key, object).
  std::vector<std::pair<std::string, YamlObject>> getObjectMap(const std::string& key) const;

  /// Throws InputError naming the first key that no getter read.
  void finish() const;
  /// Throws InputError "SOURCE: PATH.key: what".
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;
  /// "PATH.key" as used in messages.
  std::string where(const std::string& key) const;
  const std::string& source() const { return source_; }

 private:
  YAML::Node child(const std::string& key) const;

  std::unique_ptr<YAML::Node> node_;
  std::string source_;
  std::string path_;
  mutable std::set<std::string> used_;
};

}  // namespace ferroclimb
