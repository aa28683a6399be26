// One exception type for bad input anywhere in deepref (a scene, an EXR, a
// command line, a path). Library code throws it with a message that names the
// file and the place in it; only tools/ catches it, prints one line and exits.
#pragma once

#include <stdexcept>
#include <string>

namespace deepref {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Thrown for a malformed command line; tools/ exits with status 2 for it.
class UsageError : public Error {
 public:
  using Error::Error;
};

}  // namespace deepref
