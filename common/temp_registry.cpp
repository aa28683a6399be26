// The registry of named temporaries (walked by the executable's signal
// handler, so only lock-free atomics and fixed arrays) and the sweep that
// removes stale temporaries of dead processes.
#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <string>

#include "common/atomic_file.h"
#include "common/atomic_file_detail.h"

namespace deepref {

namespace {

constexpr int kSlots = 256;
constexpr size_t kPathBytes = 4096;
enum SlotState : int { kFree = 0, kFilling = 1, kLive = 2, kSignalled = 3 };

struct Slot {
  std::atomic<int> state{kFree};
  char path[kPathBytes];
};
Slot gSlots[kSlots];
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs lock-free atomics");

/// The PID of a `.NAME.tmp-PID-N` file name, or -1 if `name` does not match exactly.
long temporaryPid(const char* name) {
  const size_t n = std::strlen(name);
  if (n < 2 || name[0] != '.') return -1;
  size_t i = n;
  while (i > 0 && name[i - 1] >= '0' && name[i - 1] <= '9') --i;  // N
  if (i == n || i == 0 || name[i - 1] != '-') return -1;
  const size_t pidEnd = i - 1;
  size_t p = pidEnd;
  while (p > 0 && name[p - 1] >= '0' && name[p - 1] <= '9') --p;  // PID
  if (p == pidEnd || pidEnd - p > 9) return -1;
  static const char kTag[] = ".tmp-";
  const size_t tag = sizeof kTag - 1;
  if (p < tag + 2 || std::strncmp(name + p - tag, kTag, tag) != 0) return -1;  // needs a NAME of 1+ chars
  long pid = 0;
  for (size_t k = p; k < pidEnd; ++k) pid = pid * 10 + (name[k] - '0');
  return pid;
}

bool processIsDead(long pid) {
  if (pid <= 0) return false;
  return kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH;  // EPERM: alive, someone else's
}

}  // namespace

namespace detail {

int registerTemporary(const std::string& path) noexcept {
  if (path.size() >= kPathBytes) return -1;
  for (int i = 0; i < kSlots; ++i) {
    int expected = kFree;
    if (!gSlots[i].state.compare_exchange_strong(expected, kFilling)) continue;
    std::memcpy(gSlots[i].path, path.c_str(), path.size() + 1);
    gSlots[i].state.store(kLive);
    return i;
  }
  return -1;
}

void releaseTemporary(int slot) noexcept {
  if (slot < 0 || slot >= kSlots) return;
  int expected = kLive;
  gSlots[slot].state.compare_exchange_strong(expected, kFree);  // kSignalled: the handler owns it now
}

}  // namespace detail

void removeTemporariesOnSignal() noexcept {
  for (Slot& slot : gSlots) {
    int expected = kLive;
    if (slot.state.compare_exchange_strong(expected, kSignalled)) unlink(slot.path);
  }
}

size_t removeStaleTemporaries(const std::string& folder) noexcept {
  const int dirFd = open(folder.empty() ? "." : folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dirFd < 0) return 0;
  DIR* dir = fdopendir(dirFd);
  if (!dir) {
    close(dirFd);
    return 0;
  }
  size_t removed = 0;
  while (const dirent* entry = readdir(dir)) {
    const long pid = temporaryPid(entry->d_name);
    if (pid < 0 || pid == getpid() || !processIsDead(pid)) continue;
    struct stat st {};
    if (fstatat(dirFd, entry->d_name, &st, AT_SYMLINK_NOFOLLOW) != 0) continue;
    if (!S_ISREG(st.st_mode) || st.st_uid != geteuid()) continue;
    if (unlinkat(dirFd, entry->d_name, 0) == 0) ++removed;
  }
  closedir(dir);
  return removed;
}

}  // namespace deepref
