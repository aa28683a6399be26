// Writing outputs atomically: every file deepref writes goes to a temporary
// file in the destination folder and is renamed into place only when complete,
// so a failure never leaves a truncated or half-written output behind.
#pragma once

#include <string>

namespace deepref {

class AtomicOutputFile {
 public:
  /// Chooses a unique temporary path beside `finalPath`. Throws deepref::Error
  /// naming the path when its folder does not exist or is not writable.
  explicit AtomicOutputFile(std::string finalPath);
  /// Removes the temporary file unless commit() succeeded.
  ~AtomicOutputFile();
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

  /// Where to write the content.
  const std::string& tempPath() const { return tempPath_; }
  const std::string& finalPath() const { return finalPath_; }
  /// Renames the temporary file onto the final path; throws deepref::Error on failure.
  void commit();

 private:
  std::string finalPath_;
  std::string tempPath_;
  bool committed_ = false;
};

}  // namespace deepref
