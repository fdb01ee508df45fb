#pragma once
// Writing output files so that a reader never sees half of one: write beside the target, then
// rename over it.

#include <functional>
#include <string>

namespace ferroclimb {

/// Calls `write(temporary_path)` with a path in the target's folder; if it returns true the
/// temporary file is renamed to `path`, otherwise (or on an exception) it is removed. Throws
/// RunError naming `path` if writing or renaming fails.
void writeFileAtomically(const std::string& path,
                         const std::function<bool(const std::string&)>& write);

/// Writes `text` to `path` atomically.
void writeTextAtomically(const std::string& path, const std::string& text);

}  // namespace ferroclimb

namespace ferroclimb {

/// An output folder that appears whole or not at all: files are written into a temporary folder
/// beside the target, which commit() renames to the target (replacing an existing one); without
/// commit() it is removed.
class AtomicFolder {
 public:
  /// An existing target is replaced only if it is empty or holds `marker` (a file this kind of
  /// output always writes, e.g. report.json): anything else is the user's and gives an InputError.
  /// Throws RunError if the parent folder does not exist or the temporary folder cannot be made.
  AtomicFolder(const std::string& path, const std::string& marker);
  ~AtomicFolder();
  AtomicFolder(const AtomicFolder&) = delete;
  AtomicFolder& operator=(const AtomicFolder&) = delete;

  /// Path of `name` inside the temporary folder.
  std::string file(const std::string& name) const;
  const std::string& target() const { return target_; }
  void commit();

 private:
  std::string target_;
  std::string partial_;
  bool committed_ = false;
};

}  // namespace ferroclimb
