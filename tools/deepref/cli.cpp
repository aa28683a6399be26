#include "tools/deepref/cli.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <map>
#include <memory>
#include <new>
#include <sstream>

#include "common/error.h"
#include "common/memory_budget.h"

namespace deepref::cli {

namespace {

/// The synopsis of each declared app (CLI11 2.1 has no field for one).
std::map<const CLI::App*, std::string>& synopses() {
  static std::map<const CLI::App*, std::string> table;
  return table;
}

/// The addCheck() checks of each declared app, in declaration order.
std::map<const CLI::App*, std::vector<std::function<void()>>>& checks() {
  static std::map<const CLI::App*, std::vector<std::function<void()>>> table;
  return table;
}

/// "-o, --output" (short names first, as the help has always shown them).
std::string optionNames(const CLI::Option* o) {
  std::string names;
  for (const std::string& n : o->get_snames()) names += (names.empty() ? "-" : ", -") + n;
  for (const std::string& n : o->get_lnames()) names += (names.empty() ? "--" : ", --") + n;
  return names;
}

/// How an option is named in a message: its long name, else its short or positional name.
std::string messageName(const CLI::Option* o) {
  if (!o->get_lnames().empty()) return "--" + o->get_lnames().front();
  if (!o->get_snames().empty()) return "-" + o->get_snames().front();
  return o->get_name();
}

/// deepref's help layout: usage line, description, arguments, options, each
/// entry's help on its own indented line.
class HelpFormatter : public CLI::Formatter {
 public:
  std::string make_help(const CLI::App* app, std::string, CLI::AppFormatMode) const override {
    std::ostringstream out;
    const auto s = synopses().find(app);
    out << "usage: " << app->get_name() << (s == synopses().end() || s->second.empty() ? "" : " " + s->second)
        << "\n\n"
        << app->get_description() << "\n";
    const std::vector<const CLI::Option*> positionals =
        app->get_options([](const CLI::Option* o) { return o->get_positional() && !o->nonpositional(); });
    if (!positionals.empty()) {
      out << "\narguments:\n";
      for (const CLI::Option* o : positionals) out << "  " << o->get_name() << "\n      " << o->get_description() << "\n";
    }
    out << "\noptions:\n";
    const CLI::Option* help = app->get_help_ptr();
    const CLI::Option* budget = app->get_option_no_throw("--max-memory");
    for (const CLI::Option* o : app->get_options([](const CLI::Option* o) { return o->nonpositional(); })) {
      if (o == help || o == budget) continue;  // the options of every command come last
      out << "  " << optionNames(o);
      if (o->get_type_size() != 0 && !o->get_type_name().empty()) out << " " << o->get_type_name();
      out << "\n      " << o->get_description();
      if (!o->get_default_str().empty()) out << " (default: " << o->get_default_str() << ")";
      out << "\n";
    }
    out << "  -h, --help\n      show this help\n";
    if (budget)
      out << "  --max-memory SIZE\n      " << budget->get_description() << " (default: " << budget->get_default_str()
          << ")\n";
    return out.str();
  }
};

void printOverview(std::ostream& out) {
  out << "deepref " DEEPREF_VERSION ": reference renderer and toolset for deep images with subpixel masks\n\n"
         "usage: deepref COMMAND [ARGS...]    (deepref COMMAND --help for its options)\n\ncommands:\n";
  size_t width = 0;
  for (const Command& c : commands()) width = std::max(width, std::string(c.name).size());
  for (const Command& c : commands()) {
    std::string name = c.name;
    name.resize(width + 2, ' ');
    out << "  " << name << c.summary << "\n";
  }
}

/// The one error line: control characters and inner newlines of the message
/// (which may quote an input) are shown escaped, so it stays one line.
int fail(std::string message, int status) {
  while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) message.pop_back();
  std::cerr << "deepref: error: " << escapeText(message) << "\n";
  return status;
}

/// --max-memory SIZE, on every command: the process's memory budget (common/memory_budget.h).
void addMemoryBudget(CLI::App& app, std::shared_ptr<std::string> text) {
  app.add_option("--max-memory", *text,
                 "memory budget: inputs and renders that would need more are refused before "
                 "allocating; bytes with an optional K, M, G or T suffix (powers of 1024); overrides "
                 "a settings file's maxMemory")
      ->type_name("SIZE")
      ->default_str("8G");
  addCheck(app, [text] {
    if (text->empty()) return;
    uint64_t bytes = 0;
    if (!parseMemorySize(*text, bytes))
      throw UsageError("--max-memory wants a size from 1M to 1024T (e.g. 256M, 8G), not '" + escapeText(*text) + "'");
    setMemoryBudget(bytes, true);
  });
}

/// Parses the arguments after the command name and runs it.
int runCommand(const Command& command, int argc, char** argv) {
  CLI::App app(command.summary, std::string("deepref ") + command.name);
  app.formatter(std::make_shared<HelpFormatter>());
  app.set_help_flag("-h,--help", "show this help");
  // The last value of a repeated option counts; a switch takes no value (--hard=0 is a mistake).
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)->disable_flag_override();
  const std::string hint = " (see deepref " + std::string(command.name) + " --help)";
  try {
    const Runner run = command.declare(app);
    addMemoryBudget(app, std::make_shared<std::string>());
    app.parse_complete_callback([&app] {
      for (const std::function<void()>& check : checks()[&app]) check();
    });
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
      std::cout << app.help();
      return 0;
    } catch (const CLI::ParseError& e) {
      return fail(e.what() + hint, command.usageStatus);
    } catch (const UsageError& e) {
      return fail(e.what() + hint, command.usageStatus);
    }
    return run();
  } catch (const UsageError& e) {
    return fail(e.what(), command.usageStatus);
  } catch (const std::bad_alloc&) {
    return fail("out of memory", command.errorStatus);
  } catch (const std::exception& e) {
    return fail(e.what(), command.errorStatus);
  }
}

}  // namespace

void describe(CLI::App& app, const std::string& synopsis, const std::string& description) {
  synopses()[&app] = synopsis;
  app.description(description);
}

CLI::Validator wholeNumber(long min, long max) {
  return CLI::Validator(
      [min, max](std::string& text) -> std::string {
        char* end = nullptr;
        errno = 0;
        const long v = std::strtol(text.c_str(), &end, 10);
        if (text.empty() || *end != '\0' || errno == ERANGE || v < min || v > max)
          return "wants a whole number from " + std::to_string(min) + " to " + std::to_string(max) + ", not '" +
                 text + "'";
        return "";
      },
      "", "wholeNumber")
      .application_index(0);  // the value used: with TakeLast, earlier ones have negative indices
}

CLI::Validator finiteNumber(double min, double max) {
  return CLI::Validator(
      [min, max](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || *end != '\0' || !std::isfinite(v) || v < min || v > max) {
          std::ostringstream range;
          range << "wants a number from " << min << " to " << max << ", not '" << text << "'";
          return range.str();
        }
        return "";
      },
      "", "finiteNumber")
      .application_index(0);
}

CLI::Option* addOutput(CLI::App& app, std::string& path, const std::string& metavar, const std::string& help) {
  return app.add_option("-o,--output", path, help)->type_name(metavar)->required();
}

void exactlyOneOf(CLI::App& app, const std::vector<CLI::Option*>& options) {
  for (CLI::Option* a : options)
    for (CLI::Option* b : options)
      if (a != b) a->excludes(b);
  std::string names;
  for (size_t i = 0; i < options.size(); ++i)
    names += (i == 0 ? "" : (i + 1 == options.size() ? " and " : ", ")) + messageName(options[i]);
  const std::string message = "'" + app.get_name() + "' needs exactly one of " + names;
  addCheck(app, [options, message] {
    for (const CLI::Option* o : options)
      if (o->count() > 0) return;
    throw UsageError(message);
  });
}

void addCheck(CLI::App& app, std::function<void()> check) { checks()[&app].push_back(std::move(check)); }

int runDeepref(int argc, char** argv) {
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
  for (const Command& c : commands())
    if (name == c.name) return runCommand(c, argc - 1, argv + 1);
  return fail("unknown command '" + name + "' (deepref --help lists them)", 2);
}

void printRemappedIds(const std::string& command, const std::vector<deep::IdRemap>& remapped,
                      const std::vector<std::string>& files) {
  for (const deep::IdRemap& r : remapped)
    std::cerr << command << ": --remap-ids: " << (r.input < files.size() ? files[r.input] : "input") << ": "
              << r.channel << " " << r.from << " ('" << r.name << "'; " << r.from << " is '" << r.clashWith
              << "' in an earlier file) is now " << r.to << "\n";
}

}  // namespace deepref::cli
