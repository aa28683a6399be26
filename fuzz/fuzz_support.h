// Shared by the libFuzzer targets: the input bytes as a file the path-based
// readers can open. Every target accepts deepref::Error (bad input, rejected
// cleanly) and nothing else: a crash, a sanitizer report, a hang, an
// allocation past libFuzzer's limit or any other exception is a finding.
#pragma once

#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "common/memory_budget.h"

namespace deepref::fuzz {

/// Every target runs with a memory budget of 256 MiB (common/memory_budget.h),
/// under tools/fuzz.sh's -malloc_limit_mb=2048: an input the budget refuses
/// is a clean rejection, one it lets through must fit in libFuzzer's limit.
[[maybe_unused]] static const bool kBudgetSet = (setMemoryBudget(uint64_t{256} << 20, true), true);

/// The bytes in an anonymous in-memory file, reachable as `/proc/self/fd/N`.
class MemoryFile {
 public:
  MemoryFile(const uint8_t* data, size_t size) : fd_(memfd_create("deepref-fuzz", MFD_CLOEXEC)) {
    if (fd_ < 0) std::abort();
    for (size_t done = 0; done < size;) {
      const ssize_t n = write(fd_, data + done, size - done);
      if (n <= 0) std::abort();
      done += static_cast<size_t>(n);
    }
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  ~MemoryFile() { close(fd_); }
  MemoryFile(const MemoryFile&) = delete;
  MemoryFile& operator=(const MemoryFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  int fd_;
  std::string path_;
};

/// A private folder of this process under $TMPDIR (or /tmp), removed at exit:
/// a file input whose relative references (glTF buffer URIs) must resolve
/// somewhere harmless.
inline const std::string& scratchFolder() {
  struct Folder {
    std::string path;
    Folder() {
      const char* base = std::getenv("TMPDIR");
      path = std::string(base && *base ? base : "/tmp") + "/deepref-fuzz-" + std::to_string(getpid());
      std::filesystem::create_directories(path);
    }
    ~Folder() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Folder folder;
  return folder.path;
}

}  // namespace deepref::fuzz
