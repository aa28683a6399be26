// Internal to common/: the temporary behind an AtomicOutputFile (shared by
// atomic_file.cpp and output_set.cpp) and the registry of named temporaries
// that the signal handler walks (temp_registry.cpp).
#pragma once

#include <memory>
#include <string>

namespace deepref::detail {

/// One output being written: its temporary and where it goes. The destructor
/// discards the temporary unless place() succeeded.
struct PendingOutput {
  std::string given;     ///< the path as the caller named it (for messages)
  std::string target;    ///< where it goes: `given`, or a symlink's target
  std::string key;       ///< absolute, lexically normal `given` (OutputSet lookup)
  int fd = -1;           ///< the O_TMPFILE descriptor, or -1 (named temporary)
  std::string tempPath;  ///< `/proc/self/fd/N`, or the named temporary
  int slot = -1;         ///< registry slot of the named temporary, or -1
  bool placed = false;

  PendingOutput() = default;
  PendingOutput(const PendingOutput&) = delete;
  PendingOutput& operator=(const PendingOutput&) = delete;
  ~PendingOutput();
};

/// Puts a finished temporary in place; throws deepref::Error naming `given`.
void place(PendingOutput& output);

/// While an OutputSet is alive: takes `output` over and returns true.
/// Without one: returns false and leaves `output` alone.
bool deferToOutputSet(std::unique_ptr<PendingOutput>& output);

/// `.NAME.tmp-PID-N` in `folder` for `name`, with this process's pid and a
/// fresh N.
std::string hiddenTemporaryName(const std::string& folder, const std::string& name);

/// Records a named temporary (absolute path) for removeTemporariesOnSignal();
/// returns its slot, or -1 when the registry is full (the file is then only
/// removed by the destructor, or by a later run's removeStaleTemporaries()).
int registerTemporary(const std::string& path) noexcept;
/// Forgets a slot from registerTemporary() (-1 is ignored).
void releaseTemporary(int slot) noexcept;

}  // namespace deepref::detail
