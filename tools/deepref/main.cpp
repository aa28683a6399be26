// `deepref`: one executable, many subcommands. This file only dispatches and
// turns exceptions into one error line and an exit status: 2 for usage
// errors, 1 for every other failure.
#include <algorithm>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "common/error.h"
#include "tools/deepref/command_line.h"

namespace {

void printOverview(std::ostream& out) {
  out << "deepref " DEEPREF_VERSION ": reference renderer and toolset for deep images with subpixel masks\n\n"
         "usage: deepref COMMAND [ARGS...]    (deepref COMMAND --help for its options)\n\ncommands:\n";
  size_t width = 0;
  for (const deepref::cli::Command& c : deepref::cli::commands()) width = std::max(width, std::string(c.name).size());
  for (const deepref::cli::Command& c : deepref::cli::commands()) {
    std::string name = c.name;
    name.resize(width + 2, ' ');
    out << "  " << name << c.summary << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::ios::sync_with_stdio(true);
  if (argc < 2) {
    printOverview(std::cerr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    printOverview(std::cout);
    return 0;
  }
  if (name == "--version") {
    std::cout << "deepref " DEEPREF_VERSION "\n";
    return 0;
  }
  const std::vector<std::string> args(argv + 2, argv + argc);
  for (const deepref::cli::Command& c : deepref::cli::commands()) {
    if (name != c.name) continue;
    try {
      return c.run(args);
    } catch (const deepref::UsageError& e) {
      std::cerr << "deepref: error: " << e.what() << "\n";
      return 2;
    } catch (const std::bad_alloc&) {
      std::cerr << "deepref: error: out of memory\n";
      return 1;
    } catch (const std::exception& e) {
      std::cerr << "deepref: error: " << e.what() << "\n";
      return 1;
    }
  }
  std::cerr << "deepref: error: unknown command '" << name << "' (deepref --help lists them)\n";
  return 2;
}
