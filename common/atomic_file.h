// Writing outputs atomically: every file deepref writes is built as a
// temporary in the destination folder and put in place only when complete, so
// a failure, a signal or even SIGKILL never leaves a truncated or half-written
// output behind (docs/robustness.md). The temporary is unnamed where the file
// system allows it (O_TMPFILE, linked in on commit), else a hidden
// `.NAME.tmp-PID-N` file that the next run removes once its process is dead.
// Only regular files are ever replaced; a symlink is written through.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace deepref {

namespace detail {
struct PendingOutput;
}

class AtomicOutputFile {
 public:
  /// Creates the temporary beside `finalPath` (beside a symlink's target).
  /// Throws deepref::Error naming the path when its folder does not exist or is
  /// not writable, or when it names something other than a regular file (a
  /// directory, FIFO, device or socket, or a symlink to one).
  explicit AtomicOutputFile(std::string finalPath);
  /// Removes the temporary file unless commit() succeeded.
  ~AtomicOutputFile();
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

  /// Where to write the content: a path the writers open (and may truncate)
  /// themselves, `/proc/self/fd/N` for an unnamed temporary.
  const std::string& tempPath() const { return tempPath_; }
  const std::string& finalPath() const { return finalPath_; }
  /// Puts the finished file in place (atomically replacing a regular file), or,
  /// while an OutputSet is alive, hands it to the set. Throws deepref::Error.
  void commit();

 private:
  std::string finalPath_;
  std::string tempPath_;
  std::unique_ptr<detail::PendingOutput> pending_;
};

/// The outputs of one command, committed together. While a set is alive (at
/// most one per process), AtomicOutputFile::commit() only marks a file
/// finished and hands its temporary to the set; commit() then puts every
/// output in place in the set's order, and only if all of them are finished.
/// Destroying the set without commit() discards them all. Thread safe.
class OutputSet {
 public:
  /// `order`: the final paths in commit order, as the command names them
  /// (empty entries are ignored). Throws deepref::Error if a set is active.
  explicit OutputSet(const std::vector<std::string>& order);
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  /// A path to read back a finished, not yet committed output (one output made
  /// from another). Throws deepref::Error if `finalPath` is not finished.
  std::string readablePath(const std::string& finalPath) const;
  /// Commits every output, in order; outputs not named in the order come last,
  /// in the order they finished. Throws deepref::Error naming the outputs that
  /// are not finished (then nothing is committed) or the one that failed to go
  /// in place (those before it stay committed).
  void commit();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// Removes the `.NAME.tmp-PID-N` regular files in `folder` that belong to this
/// user and whose process PID no longer exists; returns how many it removed.
/// Never throws (an unreadable folder removes nothing).
size_t removeStaleTemporaries(const std::string& folder) noexcept;

/// For the executable's signal handler only: unlinks every named temporary
/// this process holds. Async-signal-safe (atomics and unlink only); the process
/// must exit right after it.
void removeTemporariesOnSignal() noexcept;

}  // namespace deepref
