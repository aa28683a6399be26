#include "deep/exr/exr_input.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <OpenEXR/Iex.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <sstream>

#include "common/error.h"
#include "common/file_snapshot.h"
#include "deep/exr/exr_support.h"

namespace deepref::deep::exr {

/// What the copies of an ExrInput and their cursors share: the one descriptor and the checked header bytes.
struct ExrInputState {
  std::string path;
  int fd = -1;
  uint64_t size = 0;
  std::vector<char> header;  ///< the file's first bytes, as checkHeaderSizes read and checked them
  ExrInputState() = default;
  ExrInputState(const ExrInputState&) = delete;
  ExrInputState& operator=(const ExrInputState&) = delete;
  ~ExrInputState() {
    if (fd >= 0) ::close(fd);
  }
};

namespace {

/// The words OpenEXR's own open gave these failures ("Cannot read image file "PATH". No such file or
/// directory."), so the readers' lines are what they were when OpenEXR opened files by name.
[[noreturn]] void refuseAsOpenExr(const std::string& path, int error) {
  throw Error(path + ": Cannot read image file \"" + path + "\". " + std::strerror(error) + ".");
}

/// Reads up to n bytes at `at`; returns how many (0 at the end of the file), or -1 with errno set.
ssize_t readAt(int fd, uint64_t at, char* out, size_t n) {
  size_t got = 0;
  while (got < n) {
    const ssize_t r = ::pread(fd, out + got, n - got, static_cast<off_t>(at + got));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return -1;
    if (r == 0) break;
    got += static_cast<size_t>(r);
  }
  return static_cast<ssize_t>(got);
}

/// Reads below this size go through a cursor's read-ahead (chunk headers, offset tables);
/// larger ones straight into the caller's buffer.
constexpr size_t kReadAhead = size_t{1} << 14;

}  // namespace

ExrInput::ExrInput(const std::string& path) {
  auto state = std::make_shared<ExrInputState>();
  state->path = path;
  state->fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
  if (state->fd < 0) refuseAsOpenExr(path, errno);
  struct stat st {};
  if (::fstat(state->fd, &st) != 0) refuseAsOpenExr(path, errno);
  if (S_ISDIR(st.st_mode)) refuseAsOpenExr(path, EISDIR);
  if (!S_ISREG(st.st_mode)) throw Error(path + ": " + notRegularFileText(st.st_mode));
  state->size = uint64_t(st.st_size);
  detail::HeaderBytes header(state->fd, state->size, path);
  detail::checkHeaderSizes(path, header);
  header.reach(std::min<uint64_t>(state->size, detail::HeaderBytes::kHeaderBlock));  // a file not OpenEXR: its first block
  state->header = header.release();
  state_ = std::move(state);
}

ExrInput::~ExrInput() = default;
const std::string& ExrInput::path() const { return state_->path; }
uint64_t ExrInput::size() const { return state_->size; }
uint64_t ExrInput::pinnedBytes() const { return state_->header.size(); }

ExrInput::Cursor::Cursor(const ExrInput& input) : file_(input.state_) {}

const std::string& ExrInput::Cursor::fileName() const { return file_->path; }

size_t ExrInput::Cursor::readTail(uint64_t at, char* out, size_t n) {
  if (n >= kReadAhead) {
    const ssize_t got = readAt(file_->fd, at, out, n);
    if (got < 0) Iex::throwErrnoExc();
    return static_cast<size_t>(got);
  }
  if (at < aheadAt_ || at + n > aheadAt_ + ahead_.size()) {
    ahead_.resize(kReadAhead);
    const ssize_t got = readAt(file_->fd, at, ahead_.data(), ahead_.size());
    if (got < 0) {
      ahead_.clear();
      Iex::throwErrnoExc();
    }
    ahead_.resize(static_cast<size_t>(got));
    aheadAt_ = at;
  }
  const uint64_t end = aheadAt_ + ahead_.size();
  if (at >= end) return 0;
  const size_t k = static_cast<size_t>(std::min<uint64_t>(n, end - at));
  std::memcpy(out, ahead_.data() + (at - aheadAt_), k);
  return k;
}

bool ExrInput::Cursor::read(char* out, int n) {
  if (failed_) throw Iex::InputExc("Unexpected end of file.");
  if (n < 0) {  // std::istream::read extracts nothing and fails; StdIFStream's check then returns false
    failed_ = true;
    return false;
  }
  const size_t want = static_cast<size_t>(n);
  const std::vector<char>& header = file_->header;
  size_t got = 0;
  if (pos_ < header.size()) {
    got = static_cast<size_t>(std::min<uint64_t>(want, header.size() - pos_));
    std::memcpy(out, header.data() + pos_, got);
  }
  if (got < want) {
    try {
      got += readTail(pos_ + got, out + got, want - got);
    } catch (...) {
      failed_ = true;
      throw;
    }
  }
  pos_ += got;
  if (got < want) {
    failed_ = true;
    std::ostringstream text;
    text << "Early end of file: read " << got << " out of " << n << " requested bytes.";
    throw Iex::InputExc(text.str());
  }
  return true;
}

uint64_t ExrInput::Cursor::tellg() const { return failed_ ? UINT64_MAX : pos_; }

void ExrInput::Cursor::seekg(uint64_t pos) {
  if (failed_) return;  // std::istream::seekg on a failed stream: no move, and StdIFStream does not throw
  if (pos > uint64_t(INT64_MAX)) {  // no such file offset: lseek's EINVAL, as StdIFStream reports it
    failed_ = true;
    Iex::throwErrnoExc("%T.", EINVAL);
  }
  pos_ = pos;
}

void ExrInput::Cursor::clear() { failed_ = false; }

}  // namespace deepref::deep::exr
