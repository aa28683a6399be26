// The hand-written parser of the commands not yet declared on CLI11 (cli.h);
// goes when the last of them moves. A mistake throws deepref::UsageError.
#pragma once

#include <string>
#include <vector>

#include "tools/deepref/usage_error.h"

namespace deepref::cli {

class CommandLine {
 public:
  /// `command` e.g. "flatten"; `synopsis` e.g. "IN.exr -o OUT.(exr|png) [--legacy]".
  CommandLine(std::string command, std::string synopsis, std::string description);

  /// A required (or optional) positional argument; `variadic` takes the rest.
  CommandLine& positional(std::string name, std::string help, bool optional = false, bool variadic = false);
  /// An option taking a value: --name VALUE, --name=VALUE, or -s VALUE.
  CommandLine& option(std::string longName, std::string metavar, std::string help,
                      std::string shortName = "", std::string defaultText = "");
  /// A switch without a value.
  CommandLine& flag(std::string longName, std::string help, std::string shortName = "");

  /// Parses `args` (the words after the subcommand). Returns false when --help
  /// was asked for (the help is printed to stdout). Throws UsageError on mistakes.
  bool parse(const std::vector<std::string>& args);

  bool has(const std::string& longName) const;
  std::string get(const std::string& longName, const std::string& fallback = "") const;
  /// Every value given for a repeated option, in order.
  std::vector<std::string> getAll(const std::string& longName) const;
  /// The option as an integer in [min, max]; UsageError naming the option otherwise.
  long getInt(const std::string& longName, long fallback, long min, long max) const;
  /// The option as a finite number in [min, max]; UsageError naming the option otherwise.
  double getDouble(const std::string& longName, double fallback, double min, double max) const;

  const std::vector<std::string>& positionals() const { return positionalValues_; }
  std::string usage() const;

 private:
  struct Option {
    std::string longName, shortName, metavar, help, defaultText;
    bool takesValue = true;
  };
  struct Positional {
    std::string name, help;
    bool optional = false, variadic = false;
  };
  const Option* find(const std::string& word) const;

  std::string command_, synopsis_, description_;
  std::vector<Option> options_;
  std::vector<Positional> positionalSpecs_;
  std::vector<std::pair<std::string, std::string>> values_;  // longName -> value ("" for switches)
  std::vector<std::string> positionalValues_;
};

}  // namespace deepref::cli
