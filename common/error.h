// The project-wide exception type for bad input anywhere in deepref (a scene,
// an EXR, a command line, a path). Library code throws it with a message that
// names the file and the place in it; only tools/ catches it, prints one line
// and exits. (The command line's own UsageError lives in tools/deepref.)
//
// Text that comes from an input (a name, a type, a key, a URI) reaches a
// message only through escapeText(), so a crafted file can neither clear the
// terminal nor split the one error line.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace deepref {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// `text` with every control character shown escaped: newline, carriage
/// return and tab as \n, \r, \t; the other C0 controls and DEL as \xHH; the
/// C1 controls (U+0080..U+009F, as UTF-8) as \u00HH. Everything else (other
/// UTF-8, backslashes) is kept, so escaping twice changes nothing.
std::string escapeText(std::string_view text);

/// "'" + escapeText(text) + "'": a name from an input, quoted for a message.
inline std::string quotedName(std::string_view text) { return "'" + escapeText(text) + "'"; }

}  // namespace deepref
