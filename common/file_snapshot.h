// A private copy of an input file that nobody can change, for a reader that
// checks a file with its own code before a library reads it (the VDB
// pre-check, then OpenVDB): both read the copy, so a file rewritten between
// the two reads (another process writing it, a hostile swap) cannot pass the
// check with one content and be read with another (docs/robustness.md).
//
// The copy is a sealed memfd (memfd_create, then F_SEAL_WRITE, F_SEAL_GROW,
// F_SEAL_SHRINK and F_SEAL_SEAL), reached by the path `/proc/self/fd/N`, so a
// library that opens files by name reads it. Where the kernel has no memfd or
// /proc is not mounted there is no copy: path() is the file itself and
// isPrivate() is false.
#pragma once

#include <cstdint>
#include <string>

namespace deepref {

/// The words refusing a file of type `mode` (a stat st_mode) that is neither a regular file
/// nor a directory: "is a FIFO, not a regular file" (a character device, a block device, a
/// socket), else "not a regular file". Shared by every reader that refuses such inputs.
std::string notRegularFileText(unsigned mode);

/// Refuses, with one line starting with `what`, an input path that is not a regular file,
/// without opening it (so a FIFO never blocks the reader): "no such file", "is a directory,
/// not a file", "is a FIFO, not a regular file" (or a device, a socket: notRegularFileText). For inputs that are
/// then read by name with streams (the render's glTF and settings files); a path that turns
/// into a FIFO between this check and the open is a local hostile swap it does not cover.
void checkRegularInputFile(const std::string& path, const std::string& what);

class FileSnapshot {
 public:
  /// Copies the regular file `path`. Its size is held to the memory budget
  /// first (the copy is in memory). Throws deepref::Error starting with `what`
  /// when the file cannot be opened or read, is not a regular file, or is over
  /// the budget, in checkRegularInputFile's words ("no such file", "is a FIFO, not a
  /// regular file", ...); nothing is left behind.
  FileSnapshot(const std::string& path, const std::string& what);
  ~FileSnapshot();
  FileSnapshot(const FileSnapshot&) = delete;
  FileSnapshot& operator=(const FileSnapshot&) = delete;

  /// The path to read: `/proc/self/fd/N` for the copy, else the file's own path.
  const std::string& path() const { return readPath_; }
  /// The file's size when it was copied (when it was opened, without a copy).
  uint64_t size() const { return size_; }
  /// True when path() is the private, sealed copy.
  bool isPrivate() const { return fd_ >= 0; }
  /// `text` with every occurrence of path() replaced by the file's own path, for
  /// a library's message that names the file it opened.
  std::string withOriginalPath(const std::string& text) const;

 private:
  std::string originalPath_;
  std::string readPath_;
  uint64_t size_ = 0;
  int fd_ = -1;
};

}  // namespace deepref
