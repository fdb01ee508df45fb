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
