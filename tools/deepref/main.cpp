// `deepref`: one executable, many subcommands (cli.h, commands.cpp).
#include <iostream>

#include "tools/deepref/cli.h"
#include "tools/deepref/signals.h"

int main(int argc, char** argv) {
  deepref::cli::installSignalHandlers();
  std::ios::sync_with_stdio(true);
  return deepref::cli::runDeepref(argc, argv);
}
