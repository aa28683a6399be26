// `deepref version`: the version of this build.
#include <iostream>
#include <string>
#include <vector>

#include "tools/deepref/command_line.h"

namespace deepref::cli {

int runVersionInfo(const std::vector<std::string>& args) {
  CommandLine cl("version", "", "Prints the deepref version.");
  if (!cl.parse(args)) return 0;
  std::cout << "deepref " DEEPREF_VERSION "\n";
  return 0;
}

}  // namespace deepref::cli
