#include "ferroclimb/core/yaml_reader.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

// A mapping key as text; a key that is itself a list or mapping is bad input, not a crash.
std::string keyText(const YAML::Node& key, const std::string& source, const std::string& path) {
  if (!key.IsScalar()) {
    throw InputError(source + ": " + (path.empty() ? "top level" : path) +
                     ": keys must be plain names");
  }
  return key.Scalar();
}

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items) out += (out.empty() ? "" : "|") + item;
  return out;
}

}  // namespace

YamlObject YamlObject::loadFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(path + ": cannot read file");
  return parse(text.str(), path);
}

YamlObject YamlObject::parse(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source + ": not valid YAML: " + e.what());
  }
  if (!root.IsMap()) throw InputError(source + ": the top level must be a mapping of keys");
  return YamlObject(root, source, "");
}

YamlObject::YamlObject(const YAML::Node& node, std::string source, std::string path)
    : node_(std::make_unique<YAML::Node>(node)),
      source_(std::move(source)),
      path_(std::move(path)) {
  if (!node_->IsMap())
    throw InputError(source_ + ": " + (path_.empty() ? "top level" : path_) +
                     ": must be a mapping");
}

YamlObject::YamlObject(const YamlObject& other)
    : node_(std::make_unique<YAML::Node>(*other.node_)),
      source_(other.source_),
      path_(other.path_),
      used_(other.used_) {}

YamlObject& YamlObject::operator=(const YamlObject& other) {
  if (this != &other) {
    node_ = std::make_unique<YAML::Node>(*other.node_);
    source_ = other.source_;
    path_ = other.path_;
    used_ = other.used_;
  }
  return *this;
}

YamlObject::~YamlObject() = default;

std::string YamlObject::where(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

void YamlObject::fail(const std::string& key, const std::string& what) const {
  throw InputError(source_ + ": " + where(key) + ": " + what);
}

bool YamlObject::has(const std::string& key) const {
  const YAML::Node& node = *node_;
  return node[key].IsDefined() && !node[key].IsNull();
}

std::vector<std::string> YamlObject::keys() const {
  std::vector<std::string> out;
  for (const auto& item : *node_) out.push_back(keyText(item.first, source_, path_));
  return out;
}

YAML::Node YamlObject::child(const std::string& key) const {
  used_.insert(key);
  const YAML::Node& node = *node_;
  YAML::Node value = node[key];
  if (!value.IsDefined() || value.IsNull()) fail(key, "missing");
  return value;
}

double YamlObject::getDouble(const std::string& key) const {
  const YAML::Node n = child(key);
  if (!n.IsScalar()) fail(key, "must be a number");
  double value = 0.0;
  try {
    value = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(key, "must be a number, got '" + n.Scalar() + "'");
  }
  if (!std::isfinite(value)) fail(key, "must be a finite number, got '" + n.Scalar() + "'");
  return value;
}

double YamlObject::getDouble(const std::string& key, double fallback) const {
  if (!has(key)) {
    used_.insert(key);
    return fallback;
  }
  return getDouble(key);
}

double YamlObject::getPositive(const std::string& key, bool allow_zero) const {
  const double value = getDouble(key);
  if (allow_zero ? value < 0.0 : value <= 0.0) {
    std::ostringstream what;
    what << "must be " << (allow_zero ? ">= 0" : "> 0") << ", got " << value;
    fail(key, what.str());
  }
  return value;
}

double YamlObject::getPositive(const std::string& key, double fallback, bool allow_zero) const {
  if (!has(key)) {
    used_.insert(key);
    return fallback;
  }
  return getPositive(key, allow_zero);
}

int YamlObject::getInt(const std::string& key) const {
  const YAML::Node n = child(key);
  if (!n.IsScalar()) fail(key, "must be an integer");
  try {
    return n.as<int>();
  } catch (const YAML::Exception&) {
    fail(key, "must be an integer, got '" + n.Scalar() + "'");
  }
}

int YamlObject::getInt(const std::string& key, int fallback) const {
  if (!has(key)) {
    used_.insert(key);
    return fallback;
  }
  return getInt(key);
}

bool YamlObject::getBool(const std::string& key) const {
  const YAML::Node n = child(key);
  if (!n.IsScalar()) fail(key, "must be true or false");
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    fail(key, "must be true or false, got '" + n.Scalar() + "'");
  }
}

bool YamlObject::getBool(const std::string& key, bool fallback) const {
  if (!has(key)) {
    used_.insert(key);
    return fallback;
  }
  return getBool(key);
}

std::string YamlObject::getString(const std::string& key) const {
  const YAML::Node n = child(key);
  if (!n.IsScalar()) fail(key, "must be a text value");
  return n.Scalar();
}

std::string YamlObject::getString(const std::string& key, const std::string& fallback) const {
  if (!has(key)) {
    used_.insert(key);
    return fallback;
  }
  return getString(key);
}

std::string YamlObject::getChoice(const std::string& key,
                                  const std::vector<std::string>& allowed) const {
  const std::string value = getString(key);
  for (const auto& a : allowed) {
    if (a == value) return value;
  }
  fail(key, "unknown value '" + value + "' (expected " + join(allowed) + ")");
}

std::vector<double> YamlObject::getDoubles(const std::string& key,
                                           std::optional<size_t> size) const {
  const YAML::Node n = child(key);
  if (!n.IsSequence()) fail(key, "must be a list of numbers");
  if (size && n.size() != *size) {
    fail(key, "must have " + std::to_string(*size) + " numbers, got " + std::to_string(n.size()));
  }
  std::vector<double> out;
  for (size_t i = 0; i < n.size(); ++i) {
    double value = 0.0;
    try {
      if (!n[i].IsScalar()) throw YAML::Exception(YAML::Mark(), "");
      value = n[i].as<double>();
    } catch (const YAML::Exception&) {
      fail(key, "element " + std::to_string(i) + " must be a number");
    }
    if (!std::isfinite(value)) fail(key, "element " + std::to_string(i) + " must be finite");
    out.push_back(value);
  }
  return out;
}

Eigen::Vector3d YamlObject::getVector3(const std::string& key) const {
  const auto v = getDoubles(key, 3);
  return {v[0], v[1], v[2]};
}

Eigen::Vector3d YamlObject::getVector3(const std::string& key,
                                       const Eigen::Vector3d& fallback) const {
  if (!has(key)) {
    used_.insert(key);
    return fallback;
  }
  return getVector3(key);
}

Eigen::Vector2d YamlObject::getVector2(const std::string& key) const {
  const auto v = getDoubles(key, 2);
  return {v[0], v[1]};
}

YamlObject YamlObject::getObject(const std::string& key) const {
  const YAML::Node n = child(key);
  if (!n.IsMap()) fail(key, "must be a mapping of keys");
  return YamlObject(n, source_, where(key));
}

std::vector<YamlObject> YamlObject::getObjectList(const std::string& key) const {
  const YAML::Node n = child(key);
  if (!n.IsSequence()) fail(key, "must be a list");
  std::vector<YamlObject> out;
  for (size_t i = 0; i < n.size(); ++i) {
    const std::string path = where(key) + "[" + std::to_string(i) + "]";
    if (!n[i].IsMap()) throw InputError(source_ + ": " + path + ": must be a mapping of keys");
    out.emplace_back(n[i], source_, path);
  }
  return out;
}

std::vector<std::pair<std::string, YamlObject>> YamlObject::getObjectMap(
    const std::string& key) const {
  const YAML::Node n = child(key);
  if (!n.IsMap()) fail(key, "must be a mapping of names to mappings");
  std::vector<std::pair<std::string, YamlObject>> out;
  for (const auto& item : n) {
    const std::string name = keyText(item.first, source_, where(key));
    const std::string path = where(key) + "." + name;
    if (!item.second.IsMap())
      throw InputError(source_ + ": " + path + ": must be a mapping of keys");
    out.emplace_back(name, YamlObject(item.second, source_, path));
  }
  return out;
}

void YamlObject::finish() const {
  for (const auto& item : *node_) {
    const std::string key = keyText(item.first, source_, path_);
    if (!used_.count(key)) fail(key, "unknown key");
  }
}

}  // namespace ferroclimb
