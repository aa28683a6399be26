// The table of `deepref` subcommands. Each command lives in cmd_<name>.cpp and
// declares its entry point here; add one line per command.
#include <vector>

#include "tools/deepref/command_line.h"

namespace deepref::cli {

// Entry points (cmd_*.cpp). Each parses its own arguments with CommandLine.
int runVersionInfo(const std::vector<std::string>& args);
int runMerge(const std::vector<std::string>& args);

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"version", "print the version and the libraries deepref was built with", runVersionInfo},
      {"merge", "merge deep files (union of windows and channels, sorted, optional --tidy)", runMerge},
  };
  return table;
}

}  // namespace deepref::cli
