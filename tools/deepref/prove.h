// `deepref prove`: the three proofs of docs/renderer.md ("What proves it
// works") as one command anyone can run. This header joins its two halves:
// prove_run.cpp renders the proof scenes and measures (integrity, deep
// compositing with and without masks, sample collapsing); cmd_prove.cpp
// writes the pictures and the Markdown report and checks the claims.
#pragma once

#include <string>
#include <vector>

#include "deep/compare.h"
#include "deep/flat_image.h"
#include "deep/image.h"

namespace deepref::cli {

struct ProveSettings {
  std::string outDir;
  std::string sceneDir = "scenes/proofs";  ///< where the proof settings files are
  int width = 192, height = 144;
  int threads = 0;
};

/// One flat-against-flat measurement.
struct Difference {
  double meanAbs = 0.0, maxAbs = 0.0;
  int worstX = 0, worstY = 0;
  std::string worstChannel;
  deep::FlatImage image;  ///< channel "diff": per-pixel largest absolute difference
};

/// A deep file and what it weighs.
struct DeepOutput {
  std::string path;
  deep::DeepImage image;
  size_t fileBytes = 0;
  double samplesPerPixel() const;  ///< mean over every pixel of the data window
  double samplesPerCoveredPixel() const;  ///< mean over the pixels with at least one sample
  unsigned maxSamples() const;
};

/// Everything measured on one proof scene.
struct SceneProof {
  std::string name;                 ///< e.g. "abut"
  std::string kind;                 ///< "opaque", "transparent", "motion"
  bool split = false;               ///< has parts A and B
  deep::FlatImage beauty;           ///< joint render's beauty, lambert shading (tables 1 and 3)
  DeepOutput clustered, unclustered, legacy;  ///< the joint render; legacy = toLegacy(clustered)
  Difference integrityClustered, integrityUnclustered;
  // Split scenes only, unlit: merge(A, B) flattened against the joint beauty.
  deep::FlatImage jointUnlit, maskedMerge, legacyMerge;
  Difference maskedDiff, legacyDiff;
};

/// Renders and measures one scene (settings files NAME.json, NAME_a.json,
/// NAME_b.json in sceneDir; A and B only when `split`). Files go to
/// OUTDIR/NAME/. Throws deepref::Error when a render or file fails.
SceneProof proveScene(const ProveSettings& settings, const std::string& sceneDir, const std::string& name,
                      const std::string& kind, bool split);

/// Flat comparison on R, G, B, A.
Difference difference(const deep::FlatImage& got, const deep::FlatImage& want);

}  // namespace deepref::cli
