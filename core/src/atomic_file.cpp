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
