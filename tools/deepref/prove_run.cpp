// Rendering and measuring the proof scenes for `deepref prove` (prove.h).
#include <filesystem>
#include <iostream>
#include <sstream>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"
#include "deep/legacy.h"
#include "deep/merge.h"
#include "tools/deepref/prove.h"
#include "tools/deepref/render_setup.h"

namespace deepref::cli {

namespace {

namespace fs = std::filesystem;

/// Runs `deepref render` in-process on one settings file (as `deepref render
/// PATH -o STEM.exr --beauty ... --resolution WxH --threads N --quiet` would);
/// its stdout (the list of written files) is kept out of the prove output.
void render(const ProveSettings& s, const std::string& dir, const std::string& settingsFile, const std::string& stem,
            bool cluster, const std::string& shading) {
  const std::string path = (fs::path(dir) / settingsFile).string();
  if (!fs::exists(path)) throw Error("prove: scene settings " + path + " not found (see --scenes)");
  RenderCommandArgs args;
  args.input = path;
  renderer::RenderOverrides& o = args.overrides;
  o.deepPath = stem + ".exr";
  o.beautyPath = stem + ".beauty.exr";
  o.previewPath = stem + ".preview.png";
  o.reportPath = stem + ".report.json";
  o.resolution = renderer::Resolution{s.width, s.height};
  o.threads = s.threads;
  o.noCluster = !cluster;
  if (!shading.empty()) o.shading = shading;
  args.quiet = true;
  std::cerr << "prove: render " << settingsFile << (cluster ? "" : " --no-cluster")
            << (shading.empty() ? "" : " --shading " + shading) << "\n";
  std::ostringstream captured;
  std::streambuf* old = std::cout.rdbuf(captured.rdbuf());
  int status = 1;
  try {
    status = renderCommand(args);
  } catch (...) {
    std::cout.rdbuf(old);
    throw;
  }
  std::cout.rdbuf(old);
  if (status != 0) throw Error("prove: rendering " + path + " failed with status " + std::to_string(status));
}

DeepOutput loadDeep(const std::string& path) {
  DeepOutput out;
  out.path = path;
  out.image = deep::exr::readDeep(path);
  out.fileBytes = static_cast<size_t>(fs::file_size(path));
  return out;
}

DeepOutput writeLegacy(const deep::DeepImage& image, const std::string& path) {
  deep::exr::WriteOptions options;
  options.writeMaskAndFlags = false;
  deep::exr::writeDeep(path, deep::toLegacy(image), options);
  return loadDeep(path);  // read back: what a plain reader gets
}

}  // namespace

double DeepOutput::samplesPerPixel() const {
  return image.pixelCount() ? static_cast<double>(image.totalSamples()) / static_cast<double>(image.pixelCount()) : 0.0;
}

double DeepOutput::samplesPerCoveredPixel() const {
  size_t covered = 0;
  for (uint32_t c : image.sampleCounts()) covered += c > 0;
  return covered ? static_cast<double>(image.totalSamples()) / static_cast<double>(covered) : 0.0;
}

unsigned DeepOutput::maxSamples() const {
  unsigned m = 0;
  for (uint32_t c : image.sampleCounts()) m = std::max(m, c);
  return m;
}

Difference difference(const deep::FlatImage& got, const deep::FlatImage& want) {
  const deep::CompareSummary c = deep::compareFlat(got, want, {}, {"R", "G", "B", "A"});
  Difference d;
  d.meanAbs = c.meanAbs;
  d.maxAbs = c.maxAbs;
  d.worstX = c.worstX;
  d.worstY = c.worstY;
  d.worstChannel = c.worstChannel;
  d.image = c.difference;
  return d;
}

SceneProof proveScene(const ProveSettings& s, const std::string& sceneDir, const std::string& name,
                      const std::string& kind, bool split) {
  SceneProof p;
  p.name = name;
  p.kind = kind;
  p.split = split;
  const fs::path dir = fs::path(s.outDir) / name;
  fs::create_directories(dir);
  const std::string joint = (dir / "AB").string(), naive = (dir / "AB_unclustered").string();

  // 1. Integrity, lit (lambert shading, so colours vary inside pixels): the
  // joint render clustered and not; the files read back and flattened.
  render(s, sceneDir, name + ".json", joint, true, "lambert");
  render(s, sceneDir, name + ".json", naive, false, "lambert");
  p.beauty = deep::exr::readFlat(joint + ".beauty.exr");
  p.clustered = loadDeep(joint + ".exr");
  p.unclustered = loadDeep(naive + ".exr");
  p.integrityClustered = difference(deep::flattenImage(p.clustered.image), p.beauty);
  p.integrityUnclustered = difference(deep::flattenImage(p.unclustered.image), p.beauty);
  // 3. Sample collapsing: the legacy form of the clustered render.
  p.legacy = writeLegacy(p.clustered.image, joint + "_legacy.exr");
  if (!split) return p;

  // 2. Deep compositing, with the settings' shading (unlit): A and B alone,
  // merged with masks and in legacy form, against A and B rendered together.
  const std::string together = (dir / "AB_unlit").string();
  const std::string a = (dir / "A").string(), b = (dir / "B").string();
  render(s, sceneDir, name + ".json", together, true, "");
  render(s, sceneDir, name + "_a.json", a, true, "");
  render(s, sceneDir, name + "_b.json", b, true, "");
  p.jointUnlit = deep::exr::readFlat(together + ".beauty.exr");
  const DeepOutput deepA = loadDeep(a + ".exr"), deepB = loadDeep(b + ".exr");
  const deep::DeepImage merged = deep::mergeImages({&deepA.image, &deepB.image});
  deep::exr::writeDeep((dir / "A_plus_B.exr").string(), merged);
  p.maskedMerge = deep::flattenImage(merged);
  p.maskedDiff = difference(p.maskedMerge, p.jointUnlit);

  const DeepOutput legacyA = writeLegacy(deepA.image, a + "_legacy.exr");
  const DeepOutput legacyB = writeLegacy(deepB.image, b + "_legacy.exr");
  const deep::DeepImage legacyMerged = deep::mergeImages({&legacyA.image, &legacyB.image});
  deep::exr::writeDeep((dir / "A_plus_B_legacy.exr").string(), legacyMerged,
                       [] { deep::exr::WriteOptions o; o.writeMaskAndFlags = false; return o; }());
  p.legacyMerge = deep::flattenImage(legacyMerged, deep::FlattenMode::kLegacy);
  p.legacyDiff = difference(p.legacyMerge, p.jointUnlit);
  return p;
}

}  // namespace deepref::cli
