// The executable's signal handling (never the libraries'): SIGINT, SIGTERM and
// SIGHUP remove every temporary output file the process holds and exit with
// 128 + the signal number; SIGABRT (an Embree or OpenEXR abort, std::terminate)
// removes them and then aborts as before. docs/robustness.md.
#pragma once

namespace deepref::cli {

/// Installs the handlers; call once, first thing in main().
void installSignalHandlers();

}  // namespace deepref::cli
