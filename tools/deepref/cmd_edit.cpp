#include "tools/deepref/cmd_edit.h"

#include <iostream>
#include <memory>

#include "deep/exr/deep_exr.h"

namespace deepref::cli {

namespace {

struct EditArgs {
  std::string input, output, where;
  bool first = false, second = false;
};

}  // namespace

Runner declareEditCommand(CLI::App& app, const EditCommandSpec& spec, Edit edit) {
  auto args = std::make_shared<EditArgs>();
  describe(app, spec.synopsis, spec.description);
  app.add_option("IN.exr", args->input, "deep input")->required();
  CLI::Option* first = app.add_flag(spec.first.name, args->first, spec.first.help);
  CLI::Option* second = app.add_flag(spec.second.name, args->second, spec.second.help);
  exactlyOneOf(app, {first, second});
  CLI::Option* where = app.add_option("--where", args->where, spec.whereHelp)->type_name("CHANNEL=ID,...");
  if (!spec.whereWithSecond) where->excludes(second);
  addOutput(app, args->output, "OUT.exr", "deep output file");
  return [args, edit] {
    deep::DeepImage image = deep::exr::readDeep(args->input);
    const deep::SampleSelector selected =
        args->where.empty() ? deep::SampleSelector{} : deep::SampleSelector::parse(args->where, image);
    const std::string counted = edit(image, args->first, selected);
    deep::exr::writeDeep(args->output, image);  // atomic: a temporary file renamed into place
    std::cout << counted << " -> " << args->output << "\n";
    return 0;
  };
}

}  // namespace deepref::cli
