#include "tools/deepref/command_line.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "common/error.h"

namespace deepref::cli {

CommandLine::CommandLine(std::string command, std::string synopsis, std::string description)
    : command_(std::move(command)), synopsis_(std::move(synopsis)), description_(std::move(description)) {}

CommandLine& CommandLine::positional(std::string name, std::string help, bool optional, bool variadic) {
  positionalSpecs_.push_back({std::move(name), std::move(help), optional, variadic});
  return *this;
}

CommandLine& CommandLine::option(std::string longName, std::string metavar, std::string help,
                                 std::string shortName, std::string defaultText) {
  options_.push_back({std::move(longName), std::move(shortName), std::move(metavar), std::move(help),
                      std::move(defaultText), true});
  return *this;
}

CommandLine& CommandLine::flag(std::string longName, std::string help, std::string shortName) {
  options_.push_back({std::move(longName), std::move(shortName), "", std::move(help), "", false});
  return *this;
}

const CommandLine::Option* CommandLine::find(const std::string& word) const {
  for (const Option& o : options_)
    if (word == o.longName || (!o.shortName.empty() && word == o.shortName)) return &o;
  return nullptr;
}

bool CommandLine::parse(const std::vector<std::string>& args) {
  values_.clear();
  positionalValues_.clear();
  bool onlyPositionals = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& word = args[i];
    if (!onlyPositionals && (word == "--help" || word == "-h")) {
      std::cout << usage();
      return false;
    }
    if (!onlyPositionals && word == "--") {
      onlyPositionals = true;
      continue;
    }
    if (!onlyPositionals && word.size() > 1 && word[0] == '-' &&
        !(std::isdigit(static_cast<unsigned char>(word[1])) || word[1] == '.')) {
      std::string name = word, inlineValue;
      bool hasInline = false;
      const size_t eq = word.find('=');
      if (word.rfind("--", 0) == 0 && eq != std::string::npos) {
        name = word.substr(0, eq);
        inlineValue = word.substr(eq + 1);
        hasInline = true;
      }
      const Option* o = find(name);
      if (!o) throw UsageError("unknown option '" + name + "' for 'deepref " + command_ + "' (see --help)");
      if (!o->takesValue) {
        if (hasInline) throw UsageError("option " + o->longName + " takes no value");
        values_.emplace_back(o->longName, "");
        continue;
      }
      if (hasInline) {
        values_.emplace_back(o->longName, inlineValue);
      } else {
        if (i + 1 >= args.size()) throw UsageError("option " + o->longName + " needs a value (" + o->metavar + ")");
        values_.emplace_back(o->longName, args[++i]);
      }
      continue;
    }
    positionalValues_.push_back(word);
  }
  size_t required = 0;
  bool variadic = false;
  for (const Positional& p : positionalSpecs_) {
    if (!p.optional) ++required;
    variadic = variadic || p.variadic;
  }
  if (positionalValues_.size() < required) {
    const Positional& missing = positionalSpecs_[positionalValues_.size()];
    throw UsageError("'deepref " + command_ + "' needs " + missing.name + " (usage: deepref " + command_ + " " +
                     synopsis_ + ")");
  }
  if (!variadic && positionalValues_.size() > positionalSpecs_.size()) {
    throw UsageError("unexpected argument '" + positionalValues_[positionalSpecs_.size()] + "' for 'deepref " +
                     command_ + "' (see --help)");
  }
  return true;
}

bool CommandLine::has(const std::string& longName) const {
  for (const auto& kv : values_)
    if (kv.first == longName) return true;
  return false;
}

std::string CommandLine::get(const std::string& longName, const std::string& fallback) const {
  std::string result = fallback;
  for (const auto& kv : values_)
    if (kv.first == longName) result = kv.second;  // the last one wins
  return result;
}

std::vector<std::string> CommandLine::getAll(const std::string& longName) const {
  std::vector<std::string> all;
  for (const auto& kv : values_)
    if (kv.first == longName) all.push_back(kv.second);
  return all;
}

long CommandLine::getInt(const std::string& longName, long fallback, long min, long max) const {
  if (!has(longName)) return fallback;
  const std::string text = get(longName);
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno == ERANGE || v < min || v > max) {
    throw UsageError("option " + longName + " wants a whole number from " + std::to_string(min) + " to " +
                     std::to_string(max) + ", not '" + text + "'");
  }
  return v;
}

double CommandLine::getDouble(const std::string& longName, double fallback, double min, double max) const {
  if (!has(longName)) return fallback;
  const std::string text = get(longName);
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v) || v < min || v > max) {
    std::ostringstream range;
    range << min << " to " << max;
    throw UsageError("option " + longName + " wants a number from " + range.str() + ", not '" + text + "'");
  }
  return v;
}

std::string CommandLine::usage() const {
  std::ostringstream out;
  out << "usage: deepref " << command_ << " " << synopsis_ << "\n\n" << description_ << "\n";
  if (!positionalSpecs_.empty()) {
    out << "\narguments:\n";
    for (const Positional& p : positionalSpecs_) out << "  " << p.name << "\n      " << p.help << "\n";
  }
  out << "\noptions:\n";
  for (const Option& o : options_) {
    out << "  " << (o.shortName.empty() ? "" : o.shortName + ", ") << o.longName;
    if (o.takesValue) out << " " << o.metavar;
    out << "\n      " << o.help;
    if (!o.defaultText.empty()) out << " (default: " << o.defaultText << ")";
    out << "\n";
  }
  out << "  -h, --help\n      show this help\n";
  return out.str();
}

}  // namespace deepref::cli
