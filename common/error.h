// The project-wide exception type for bad input anywhere in deepref (a scene,
// an EXR, a command line, a path). Library code throws it with a message that
// names the file and the place in it; only tools/ catches it, prints one line
// and exits. (The command line's own UsageError lives in tools/deepref.)
#pragma once

#include <stdexcept>
#include <string>

namespace deepref {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace deepref
