// `deepref premult`: folds subpixel-mask coverage into colour and alpha, or
// back (deep/edit.h), the paper's DeepPremult.
#include <string>

#include "tools/deepref/cmd_edit.h"

namespace deepref::cli {

Runner declarePremult(CLI::App& app) {
  EditCommandSpec spec;
  spec.synopsis = "IN.exr --by-coverage|--inverse [--where CHANNEL=ID,...] -o OUT.exr";
  spec.description =
      "--by-coverage: every sample with a partial mask (n of 64 subpixels) gets colour and alpha\n"
      "times n/64, its mask cleared and the partial-coverage flags (ADDITIVE, count 4n), so a\n"
      "plain OpenEXR flattener composites it alone correctly; its old mask words are kept in the\n"
      "AOV channels deepref.premult.maskLow/maskHigh. --inverse divides back and restores the masks\n"
      "(premult then --inverse is the identity, up to float rounding of colour and alpha). Folded\n"
      "samples are members of additive groups (side by side); where one lay behind another's\n"
      "subpixels, a zero ADDITIVE sample closes the group first (--inverse removes it).";
  spec.first = {"--by-coverage", "fold mask coverage into colour and alpha"};
  spec.second = {"--inverse", "undo a previous --by-coverage"};
  spec.whereHelp = "--by-coverage only: samples with these ids";
  spec.whereWithSecond = false;
  return declareEditCommand(app, spec, [](deep::DeepImage& image, bool fold, const deep::SampleSelector& where) {
    const deep::PremultStats stats = fold ? deep::premultiplyByCoverage(image, where)
                                          : deep::unpremultiplyByCoverage(image);
    std::string line = (fold ? "premultiplied by coverage " : "unpremultiplied ") + std::to_string(stats.changed) +
                       " of " + std::to_string(image.totalSamples()) + " samples";
    if (stats.skipped)
      line += " (" + std::to_string(stats.skipped) +
              (fold ? " additive samples left as they were" : " with a coverage count but no stored mask left as they were") +
              ")";
    if (stats.fillers)
      line += fold ? ", " + std::to_string(stats.fillers) + " zero samples added to close additive groups"
                   : ", " + std::to_string(stats.fillers) + " zero group-closing samples removed";
    return line;
  });
}

}  // namespace deepref::cli
