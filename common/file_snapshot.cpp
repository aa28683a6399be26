#include "common/file_snapshot.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

#include "common/error.h"
#include "common/memory_budget.h"

namespace deepref {

namespace {

/// Closes a descriptor at the end of a scope unless released.
struct FdGuard {
  int fd = -1;
  ~FdGuard() {
    if (fd >= 0) ::close(fd);
  }
  int release() {
    const int f = fd;
    fd = -1;
    return f;
  }
};

std::string reason(int error) { return std::strerror(error); }

/// Writes all of `bytes` to `fd`; false on an error (errno set).
bool writeAll(int fd, const char* data, size_t bytes) {
  while (bytes > 0) {
    const ssize_t n = ::write(fd, data, bytes);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    data += n;
    bytes -= size_t(n);
  }
  return true;
}

/// Copies the rest of `in` into `out`; returns the bytes copied. Throws on a read error.
uint64_t copyAll(int in, int out, const std::string& what) {
  std::vector<char> buffer(size_t{1} << 18);
  uint64_t total = 0;
  for (;;) {
    const ssize_t n = ::read(in, buffer.data(), buffer.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw Error(what + ": cannot read the file (" + reason(errno) + ")");
    if (n == 0) return total;
    if (!writeAll(out, buffer.data(), size_t(n)))
      throw Error(what + ": cannot copy the file into memory (" + reason(errno) + ")");
    total += uint64_t(n);
  }
}

/// The refusal of a path that cannot be opened (errno `err`), in the words of every input.
[[noreturn]] void refuseUnopened(const std::string& what, int err) {
  if (err == ENOENT || err == ENOTDIR) throw Error(what + ": no such file");
  throw Error(what + ": cannot open the file (" + reason(err) + ")");
}

/// The refusal of a file of `mode` that is not a regular file.
[[noreturn]] void refuseNotRegular(const std::string& what, unsigned mode) {
  if (S_ISDIR(mode)) throw Error(what + ": is a directory, not a file");
  throw Error(what + ": " + notRegularFileText(mode));
}

}  // namespace

std::string notRegularFileText(unsigned mode) {
  const char* kind = S_ISFIFO(mode)   ? "a FIFO"
                     : S_ISCHR(mode)  ? "a character device"
                     : S_ISBLK(mode)  ? "a block device"
                     : S_ISSOCK(mode) ? "a socket"
                                      : nullptr;
  return kind ? "is " + std::string(kind) + ", not a regular file" : "not a regular file";
}

void checkRegularInputFile(const std::string& path, const std::string& what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) refuseUnopened(what, errno);
  if (!S_ISREG(st.st_mode)) refuseNotRegular(what, st.st_mode);
}

FileSnapshot::FileSnapshot(const std::string& path, const std::string& what) : originalPath_(path) {
  FdGuard in{::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK)};
  if (in.fd < 0) refuseUnopened(what, errno);
  struct stat st {};
  if (::fstat(in.fd, &st) != 0) throw Error(what + ": cannot read the file's size (" + reason(errno) + ")");
  if (!S_ISREG(st.st_mode)) refuseNotRegular(what, st.st_mode);
  size_ = uint64_t(st.st_size);
  checkMemoryBudget(what + ": the file's copy in memory", size_);
  FdGuard copy{::memfd_create("deepref-input", MFD_CLOEXEC | MFD_ALLOW_SEALING)};
  const std::string proc = copy.fd >= 0 ? "/proc/self/fd/" + std::to_string(copy.fd) : std::string();
  if (copy.fd < 0 || ::access(proc.c_str(), R_OK) != 0) {  // no memfd, or no /proc: read the file itself
    readPath_ = path;
    return;
  }
  size_ = copyAll(in.fd, copy.fd, what);
  constexpr int kSeals = F_SEAL_WRITE | F_SEAL_GROW | F_SEAL_SHRINK | F_SEAL_SEAL;
  if (::fcntl(copy.fd, F_ADD_SEALS, kSeals) != 0)
    throw Error(what + ": cannot seal the file's copy in memory (" + reason(errno) + ")");
  readPath_ = proc;
  fd_ = copy.release();
}

FileSnapshot::~FileSnapshot() {
  if (fd_ >= 0) ::close(fd_);
}

std::string FileSnapshot::withOriginalPath(const std::string& text) const {
  if (readPath_ == originalPath_) return text;
  std::string out;
  size_t from = 0;
  for (size_t at; (at = text.find(readPath_, from)) != std::string::npos;) {
    const size_t end = at + readPath_.size();
    // "/proc/self/fd/1" is not the start of "/proc/self/fd/12".
    const bool longer = end < text.size() && text[end] >= '0' && text[end] <= '9';
    out.append(text, from, at - from);
    out += longer ? readPath_ : originalPath_;
    from = end;
  }
  out.append(text, from, std::string::npos);
  return out;
}

}  // namespace deepref
