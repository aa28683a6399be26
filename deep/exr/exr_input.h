// An EXR input file opened once, with its header read once, checked and kept:
// the one way the readers of deep_exr.h and stitch.h reach OpenEXR. The header
// pre-check (docs/robustness.md) and OpenEXR read the same header bytes, so a
// file rewritten in place or swapped by rename after the check cannot pass the
// check with one header and reach OpenEXR with another; the rest of the file
// (chunk offsets and chunks, which OpenEXR treats as untrusted anyway) is read
// from the same descriptor, never by name again. Includes nothing of OpenEXR.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace deepref::deep::exr {

class ExrInput {
 public:
  /// Opens `path` read-only (O_CLOEXEC, and O_NONBLOCK so a FIFO never blocks),
  /// reads its header bytes and runs the header pre-check on them. Throws
  /// deepref::Error with one line naming the file: a file that cannot be
  /// opened and a directory as OpenEXR words them ("Cannot read image file
  /// "PATH". No such file or directory."), a FIFO, device or socket as "is a
  /// FIFO, not a regular file", a hostile header as the pre-check words it.
  explicit ExrInput(const std::string& path);
  ~ExrInput();
  ExrInput(const ExrInput&) = default;  ///< copies share the descriptor and the header bytes
  ExrInput& operator=(const ExrInput&) = default;

  /// The path given, which OpenEXR's and our messages name.
  const std::string& path() const;
  /// The file's size when it was opened.
  uint64_t size() const;
  /// How many of the file's first bytes are held in memory (the checked header
  /// and the rest of the block it ends in); bytes past them are read from the descriptor.
  uint64_t pinnedBytes() const;

  /// A read position of its own on the input, with the exact behaviour of
  /// OpenEXR 3.1's Imf::StdIFStream (the IStream the readers had when they
  /// opened files by name): read(c, n) copies n bytes and returns true (also
  /// for the file's last byte, as StdIFStream does), throws Iex::InputExc
  /// "Early end of file: read K out of N requested bytes." when fewer are left
  /// (the K bytes copied, the position after them) and an Iex errno exception on
  /// a read error; either leaves the cursor failed: read throws "Unexpected end
  /// of file.", seekg does nothing and tellg returns UINT64_MAX until clear().
  /// A negative n fails the cursor and returns false (std::istream::read's
  /// behaviour under StdIFStream). Positions past the end are allowed.
  /// Several cursors on one input read independently (pread, no shared offset).
  class Cursor {
   public:
    explicit Cursor(const ExrInput& input);
    const std::string& fileName() const;
    bool read(char* out, int n);
    uint64_t tellg() const;
    void seekg(uint64_t pos);
    void clear();

   private:
    /// Copies up to n bytes at `at` past the pinned bytes; returns how many (0: end of file).
    size_t readTail(uint64_t at, char* out, size_t n);

    std::shared_ptr<const struct ExrInputState> file_;
    uint64_t pos_ = 0;
    bool failed_ = false;
    std::vector<char> ahead_;  ///< read-ahead of the tail: bytes [aheadAt_, aheadAt_ + ahead_.size())
    uint64_t aheadAt_ = 0;
  };

 private:
  std::shared_ptr<const struct ExrInputState> state_;
};

}  // namespace deepref::deep::exr
