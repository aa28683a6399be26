// `deepref`: one executable, many subcommands (cli.h, commands.cpp).
#include <iostream>

#include "tools/deepref/cli.h"

int main(int argc, char** argv) {
  std::ios::sync_with_stdio(true);
  return deepref::cli::runDeepref(argc, argv);
}
