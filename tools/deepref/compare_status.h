// The exit status of the comparing commands, `deepref diff` and `deepref
// regress`: one code per outcome, so that a script can tell a difference in
// values from a difference in structure, an unreadable file and a mistake on
// the command line. 0, 1 and 2 are idiff's. Every other command exits 0, 1
// (an error) or 2 (a usage error).
#pragma once

namespace deepref::cli {

enum CompareStatus : int {
  kCompareSame = 0,        ///< every difference within --warn (diff), every case agrees (regress)
  kCompareWarning = 1,     ///< a difference over --warn but none over --fail
  kCompareFailure = 2,     ///< a difference over --fail (diff) or over --threshold (regress)
  kCompareStructural = 3,  ///< sample counts, masks, flags, ids or channel sets differ; for regress
                           ///< also a case whose output is missing or has another data window
  kCompareUnreadable = 4,  ///< an input cannot be read (or an output written); for regress also the
                           ///< compositor failing to run (a non-zero exit)
  kCompareUsage = 5,       ///< a mistake on the command line
};

}  // namespace deepref::cli
