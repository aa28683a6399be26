// The `deepref` command line, declared once on CLI11 (Debian libcli11-dev):
// every subcommand declares its positionals and options on a CLI::App, each
// bound to a field of a state object that the command's Runner owns, so that
// nothing is looked up by string after parsing. Help text, usage errors and
// their exit status are formatted here for every command alike.
//
// A command file (cmd_<name>.cpp) defines
//   Runner declareName(CLI::App& app);
// which calls describe(), adds its arguments and returns the function that
// runs the command once parsing succeeded. commands.cpp lists them.
//
// Every option keeps the last value when it is given more than once; a value
// may follow as the next word or after '=' (--max=5), and may be negative
// (--warn -1 is a value, not an option); "--" ends the options.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "deep/merge.h"
#include "tools/deepref/usage_error.h"

namespace deepref::cli {

/// Runs a parsed command; returns its exit status. May throw deepref::Error
/// (the command's error status) or UsageError (its usage status).
using Runner = std::function<int()>;

/// One subcommand of `deepref`.
struct Command {
  const char* name;
  const char* summary;
  Runner (*declare)(CLI::App& app);  ///< adds the arguments, returns the runner
  int usageStatus = 2;               ///< exit status of a usage error
  int errorStatus = 1;  ///< exit status of a deepref::Error (an unreadable input, ...)
};

/// Every subcommand, in the order `deepref --help` lists them (commands.cpp).
const std::vector<Command>& commands();

/// What `--help` prints above the arguments: "usage: deepref NAME SYNOPSIS",
/// a blank line, then `description` (which may span lines).
void describe(CLI::App& app, const std::string& synopsis, const std::string& description);

/// A whole number in [min, max]; the message names the range and the text given.
/// Both validators check the value that counts (the last given), as before.
CLI::Validator wholeNumber(long min, long max);
/// A finite number in [min, max]; the message names the range and the text given.
CLI::Validator finiteNumber(double min, double max);

/// `-o, --output METAVAR`, required, bound to `path`.
CLI::Option* addOutput(CLI::App& app, std::string& path, const std::string& metavar, const std::string& help);

/// Exactly one of `options` must be given: they exclude each other, and giving
/// none is a usage error "'deepref NAME' needs exactly one of A, B and C".
void exactlyOneOf(CLI::App& app, const std::vector<CLI::Option*>& options);

/// A check of the parsed arguments that CLI11 cannot declare; runs after
/// parsing, before the command, and throws UsageError for a mistake.
void addCheck(CLI::App& app, std::function<void()> check);

/// One line on stderr per id renumbered by --remap-ids (merge, holdout): "COMMAND:
/// --remap-ids: FILE: CHANNEL FROM ('NAME'; FROM is 'OTHER' in an earlier file) is now TO".
void printRemappedIds(const std::string& command, const std::vector<deep::IdRemap>& remapped,
                      const std::vector<std::string>& files);

/// Parses `deepref COMMAND ARGS...` and runs the command: the process's exit
/// status. Errors become one line "deepref: error: ..." on stderr.
int runDeepref(int argc, char** argv);

}  // namespace deepref::cli
