#include "common/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "common/error.h"

namespace deepref {

namespace {
std::atomic<unsigned> gCounter{0};
}

AtomicOutputFile::AtomicOutputFile(std::string finalPath) : finalPath_(std::move(finalPath)) {
  namespace fs = std::filesystem;
  if (finalPath_.empty()) throw Error("output path is empty");
  std::error_code ec;
  if (fs::is_directory(finalPath_, ec)) throw Error(finalPath_ + ": is a directory, cannot write a file there");
  fs::path dir = fs::path(finalPath_).parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec)) throw Error(finalPath_ + ": folder '" + dir.string() + "' does not exist");
  if (access(dir.c_str(), W_OK) != 0) throw Error(finalPath_ + ": folder '" + dir.string() + "' is not writable");
  const fs::path name = fs::path(finalPath_).filename();
  tempPath_ = (dir / ("." + name.string() + ".tmp-" + std::to_string(getpid()) + "-" +
                      std::to_string(gCounter.fetch_add(1))))
                  .string();
}

AtomicOutputFile::~AtomicOutputFile() {
  if (!committed_) std::remove(tempPath_.c_str());
}

void AtomicOutputFile::commit() {
  if (std::rename(tempPath_.c_str(), finalPath_.c_str()) != 0) {
    const int err = errno;
    std::remove(tempPath_.c_str());
    throw Error(finalPath_ + ": cannot write: " + std::strerror(err));
  }
  committed_ = true;
}

}  // namespace deepref
