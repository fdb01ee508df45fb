#include "ferroclimb/core/atomic_file.h"

#include <filesystem>
#include <fstream>
#include <random>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {

void writeFileAtomically(const std::string& path,
                         const std::function<bool(const std::string&)>& write) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  if (!fs::is_directory(folder))
    throw RunError(path + ": cannot write: folder " + folder.string() + " does not exist");
  std::random_device rd;
  // Keep the extension last: some writers (OpenCV) choose the format from it.
  const fs::path temporary =
      folder / ("." + target.stem().string() + ".partial-" + std::to_string(rd() % 1000000) +
                target.extension().string());
  bool ok = false;
  try {
    ok = write(temporary.string());
  } catch (...) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw;
  }
  std::error_code ec;
  if (ok) fs::rename(temporary, target, ec);
  if (!ok || ec) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw RunError(path + ": cannot write file" + (ec ? " (" + ec.message() + ")" : ""));
  }
}

void writeTextAtomically(const std::string& path, const std::string& text) {
  writeFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.close();
    return static_cast<bool>(out);
  });
}

}  // namespace ferroclimb

namespace ferroclimb {

AtomicFolder::AtomicFolder(const std::string& path, const std::string& marker) : target_(path) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  if (fs::exists(target)) {
    const bool replaceable =
        fs::is_directory(target) && (fs::is_empty(target) || fs::exists(target / marker));
    if (!replaceable) {
      throw InputError(path + ": exists and is not an earlier output of this kind (no " + marker +
                       "); not replacing it");
    }
  }
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  if (!fs::is_directory(parent))
    throw RunError(path + ": cannot write: folder " + parent.string() + " does not exist");
  std::random_device rd;
  partial_ = (parent / (target.filename().string() + ".partial-" + std::to_string(rd() % 1000000)))
                 .string();
  std::error_code ec;
  if (!fs::create_directory(partial_, ec) || ec)
    throw RunError(path + ": cannot create " + partial_);
}

AtomicFolder::~AtomicFolder() {
  if (committed_) return;
  std::error_code ignored;
  std::filesystem::remove_all(partial_, ignored);
}

std::string AtomicFolder::file(const std::string& name) const {
  return (std::filesystem::path(partial_) / name).string();
}

void AtomicFolder::commit() {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(target_)) fs::remove_all(target_, ec);
  if (!ec) fs::rename(partial_, target_, ec);
  if (ec)
    throw RunError(target_ + ": cannot move the finished output into place (" + ec.message() + ")");
  committed_ = true;
}

}  // namespace ferroclimb
