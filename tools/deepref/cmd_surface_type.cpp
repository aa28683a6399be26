// `deepref surface-type`: hard-surface flag editing (deep/edit.h), the paper's
// DeepSurfaceType node.
#include <string>

#include "tools/deepref/cmd_edit.h"

namespace deepref::cli {

Runner declareSurfaceType(CLI::App& app) {
  EditCommandSpec spec;
  spec.synopsis = "IN.exr --hard|--volumetric [--where CHANNEL=ID,...] -o OUT.exr";
  spec.description =
      "Sets how samples interpolate over [Z, ZBack]: --hard sets flag 0x01 (linear, a surface\n"
      "whose depth inside the range is unknown), --volumetric clears it (log interpolation,\n"
      "a uniform medium). Points are unaffected in flattening either way.\n"
      "--where limits the edit to samples whose ID channel holds one of the ids (numbers, or\n"
      "names from the file's id manifest), e.g. --where objectid=3,7.";
  spec.first = {"--hard", "mark samples as hard surfaces"};
  spec.second = {"--volumetric", "mark samples as volumetric"};
  return declareEditCommand(app, spec, [](deep::DeepImage& image, bool hard, const deep::SampleSelector& where) {
    const size_t n = deep::setSurfaceType(image, hard, where);
    return (hard ? "hard surface: " : "volumetric: ") + std::to_string(n) + " of " +
           std::to_string(image.totalSamples()) + " samples";
  });
}

}  // namespace deepref::cli
