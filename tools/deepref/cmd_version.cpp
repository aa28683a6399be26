// `deepref version`: the version of this build.
#include <iostream>

#include "tools/deepref/cli.h"

namespace deepref::cli {

Runner declareVersion(CLI::App& app) {
  describe(app, "", "Prints the deepref version.");
  return [] {
    std::cout << "deepref " DEEPREF_VERSION "\n";
    return 0;
  };
}

}  // namespace deepref::cli
