#include "common/atomic_file.h"

#include <fcntl.h>
#include <limits.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "common/atomic_file_detail.h"
#include "common/error.h"

namespace deepref {

namespace fs = std::filesystem;

namespace {

std::atomic<unsigned> gCounter{0};

std::string errnoText(int err) { return std::strerror(err); }

/// What a non-regular file is, in words ("" for a regular file).
std::string kindOf(mode_t mode) {
  if (S_ISREG(mode)) return "";
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symlink";
  return "not a regular file";
}

[[noreturn]] void refuse(const std::string& given, const std::string& what) {
  throw Error(given + ": is " + what + "; deepref writes only regular files and will not replace it");
}

/// The Linux fs.protected_symlinks rule: a symlink in a sticky, world-writable
/// folder (such as /tmp) is followed only if it belongs to us or to the folder's owner.
void checkSymlinkMayBeFollowed(const std::string& given, const struct stat& link) {
  fs::path dir = fs::path(given).parent_path();
  if (dir.empty()) dir = ".";
  struct stat d {};
  if (stat(dir.c_str(), &d) != 0) return;
  const bool sticky = (d.st_mode & S_ISVTX) && (d.st_mode & S_IWOTH);
  if (sticky && link.st_uid != geteuid() && link.st_uid != d.st_uid)
    throw Error(given + ": is a symlink of another user in the sticky folder '" + dir.string() +
                "'; deepref will not write through it");
}

/// Where `given` really goes: itself, or the regular file a symlink leads to.
std::string resolveTarget(const std::string& given) {
  struct stat st {};
  if (lstat(given.c_str(), &st) != 0) return given;  // absent (or unreachable: the folder checks say why)
  if (S_ISDIR(st.st_mode)) throw Error(given + ": is a directory, cannot write a file there");
  if (!S_ISLNK(st.st_mode)) {
    if (!S_ISREG(st.st_mode)) refuse(given, kindOf(st.st_mode));
    return given;
  }
  checkSymlinkMayBeFollowed(given, st);
  char resolved[PATH_MAX];
  if (!realpath(given.c_str(), resolved))
    throw Error(given + ": is a symlink to a missing file (" + errnoText(errno) + "); deepref will not create its target");
  struct stat target {};
  if (stat(resolved, &target) != 0) throw Error(given + ": cannot follow the symlink: " + errnoText(errno));
  if (!S_ISREG(target.st_mode)) refuse(given, "a symlink to " + kindOf(target.st_mode) + " ('" + resolved + "')");
  return resolved;
}

bool tmpfileDisabled() {
  const char* v = std::getenv("DEEPREF_NO_O_TMPFILE");
  return v && *v && std::strcmp(v, "0") != 0;
}

/// An unnamed temporary in `dir`, reachable by path through /proc; false when
/// the file system (or a missing /proc) does not allow it.
bool openUnnamed(detail::PendingOutput& out, const fs::path& dir) {
  if (tmpfileDisabled()) return false;
  const int fd = open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
  if (fd < 0) return false;
  const std::string proc = "/proc/self/fd/" + std::to_string(fd);
  if (access(proc.c_str(), W_OK) != 0) {
    close(fd);
    return false;
  }
  out.fd = fd;
  out.tempPath = proc;
  return true;
}

/// A hidden `.NAME.tmp-PID-N` file in `dir`, created empty and registered.
void openNamed(detail::PendingOutput& out, const fs::path& dir, const std::string& name) {
  for (int attempt = 0; attempt < 100; ++attempt) {
    const std::string path = detail::hiddenTemporaryName(dir.string(), name);
    const int slot = detail::registerTemporary(path);
    const int fd = open(path.c_str(), O_CREAT | O_EXCL | O_WRONLY | O_CLOEXEC, 0666);
    if (fd >= 0) {
      close(fd);
      out.tempPath = path;
      out.slot = slot;
      return;
    }
    const int err = errno;
    detail::releaseTemporary(slot);
    if (err != EEXIST) throw Error(out.given + ": cannot create a temporary file in '" + dir.string() + "': " + errnoText(err));
  }
  throw Error(out.given + ": cannot find a free temporary name in '" + dir.string() + "'");
}

/// Links an unnamed temporary in as `target`, replacing a regular file there
/// through a hidden name and rename() (linkat never replaces).
void linkUnnamed(detail::PendingOutput& out, bool targetExists) {
  if (!targetExists) {
    if (linkat(AT_FDCWD, out.tempPath.c_str(), AT_FDCWD, out.target.c_str(), AT_SYMLINK_FOLLOW) == 0) return;
    if (errno != EEXIST) throw Error(out.given + ": cannot write: " + errnoText(errno));
  }
  const fs::path target(out.target);
  fs::path dir = target.parent_path();
  if (dir.empty()) dir = ".";
  for (int attempt = 0; attempt < 100; ++attempt) {
    const std::string hidden = detail::hiddenTemporaryName(dir.string(), target.filename().string());
    const int slot = detail::registerTemporary(hidden);
    if (linkat(AT_FDCWD, out.tempPath.c_str(), AT_FDCWD, hidden.c_str(), AT_SYMLINK_FOLLOW) != 0) {
      const int err = errno;
      detail::releaseTemporary(slot);
      if (err == EEXIST) continue;
      throw Error(out.given + ": cannot write: " + errnoText(err));
    }
    const bool renamed = std::rename(hidden.c_str(), out.target.c_str()) == 0;
    const int err = errno;
    if (!renamed) unlink(hidden.c_str());
    detail::releaseTemporary(slot);
    if (!renamed) throw Error(out.given + ": cannot write: " + errnoText(err));
    return;
  }
  throw Error(out.given + ": cannot find a free temporary name beside it");
}

}  // namespace

namespace detail {

std::string hiddenTemporaryName(const std::string& folder, const std::string& name) {
  return (fs::path(folder) / ("." + name + ".tmp-" + std::to_string(getpid()) + "-" +
                              std::to_string(gCounter.fetch_add(1))))
      .string();
}

PendingOutput::~PendingOutput() {
  if (fd >= 0) close(fd);  // an unnamed temporary vanishes with its last descriptor
  if (fd < 0 && !placed && !tempPath.empty()) unlink(tempPath.c_str());
  releaseTemporary(slot);
}

void place(PendingOutput& out) {
  // The target may have changed since the constructor looked: check again.
  struct stat st {};
  const bool exists = lstat(out.target.c_str(), &st) == 0;
  if (exists && S_ISDIR(st.st_mode)) throw Error(out.given + ": is a directory, cannot write a file there");
  if (exists && !S_ISREG(st.st_mode)) refuse(out.given, kindOf(st.st_mode));
  if (out.fd >= 0) {
    linkUnnamed(out, exists);
  } else if (std::rename(out.tempPath.c_str(), out.target.c_str()) != 0) {
    throw Error(out.given + ": cannot write: " + errnoText(errno));
  }
  out.placed = true;
}

}  // namespace detail

AtomicOutputFile::AtomicOutputFile(std::string finalPath) : finalPath_(std::move(finalPath)) {
  if (finalPath_.empty()) throw Error("output path is empty");
  auto out = std::make_unique<detail::PendingOutput>();
  out->given = finalPath_;
  out->target = resolveTarget(finalPath_);
  std::error_code ec;
  out->key = fs::absolute(finalPath_, ec).lexically_normal().string();
  fs::path dir = fs::path(out->target).parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec)) throw Error(finalPath_ + ": folder '" + dir.string() + "' does not exist");
  if (access(dir.c_str(), W_OK) != 0) throw Error(finalPath_ + ": folder '" + dir.string() + "' is not writable");
  removeStaleTemporaries(dir.string());
  if (!openUnnamed(*out, dir)) openNamed(*out, fs::absolute(dir, ec), fs::path(out->target).filename().string());
  tempPath_ = out->tempPath;
  pending_ = std::move(out);
}

AtomicOutputFile::~AtomicOutputFile() = default;

void AtomicOutputFile::commit() {
  if (!pending_) throw Error(finalPath_ + ": committed twice");
  if (detail::deferToOutputSet(pending_)) return;
  detail::place(*pending_);  // on failure the destructor removes the temporary
  pending_.reset();
}

}  // namespace deepref
