// `deepref matte`: matte flag editing (deep/edit.h), the paper's DeepMatte node.
#include <string>

#include "tools/deepref/cmd_edit.h"

namespace deepref::cli {

Runner declareMatte(CLI::App& app) {
  EditCommandSpec spec;
  spec.synopsis = "IN.exr --set|--clear [--where CHANNEL=ID,...] -o OUT.exr";
  spec.description =
      "Sets (--set) or clears (--clear) the matte flag 0x02: a matte sample holds out what is\n"
      "behind it by its alpha but contributes neither colour nor alpha itself. --set writes the\n"
      "samples black (OpenDCX adds a matte's stored colour) and keeps their colour in the AOVs\n"
      "deepref.matte.colourR/G/B; --clear restores it from there (a matte written before keeps\n"
      "its colour in R, G, B), so --clear undoes --set. --where as for surface-type.";
  spec.first = {"--set", "make samples matte"};
  spec.second = {"--clear", "make samples ordinary"};
  return declareEditCommand(app, spec, [](deep::DeepImage& image, bool set, const deep::SampleSelector& where) {
    const size_t n = deep::setMatte(image, set, where);
    return (set ? "matte set: " : "matte cleared: ") + std::to_string(n) + " of " +
           std::to_string(image.totalSamples()) + " samples";
  });
}

}  // namespace deepref::cli
