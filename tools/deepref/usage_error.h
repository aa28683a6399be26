// The command line's own error: a malformed command line. main() exits with
// the command's usage status for it (2, or diff's and regress's own).
#pragma once

#include "common/error.h"

namespace deepref {

/// Thrown for a malformed command line.
class UsageError : public Error {
 public:
  using Error::Error;
};

}  // namespace deepref
