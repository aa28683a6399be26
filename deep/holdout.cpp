#include "deep/holdout.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "common/error.h"
#include "deep/edit.h"
#include "deep/legacy.h"
#include "deep/merge.h"
#include "deep/pixel_work.h"
#include "deep/sample_model.h"

namespace deepref::deep {

namespace {

// Cumulative alpha of sample h in front of depth z, a point at z counting.
double alphaBefore(const DeepSample& h, double z) { return alphaInFront(shapeOf(h), z, PointAtDepth::kInFront); }

// The holdout samples covering one group of subpixels, in depth order, with the
// contract's additive groups turned into a plain "over" chain (AdditiveChain,
// deep/legacy.h): their product of (1 - alpha) is then each group's 1 - sum of alphas
// (docs/deep-format.md section 5), where independent factors would hold out too little.
struct Holdout {
  std::vector<DeepSample> chain;

  Holdout(const DeepSample* samples, const std::vector<uint32_t>& members) {
    AdditiveChain groups;
    for (uint32_t h : members) chain.push_back(groups.apply(samples[h]));
  }

  double transmission(double z) const {
    double t = 1.0;
    for (const DeepSample& h : chain) t *= 1.0 - alphaBefore(h, z);
    return t;
  }

  // The share of point sample s that stays visible: the transmission strictly in
  // front of it, times what is left of it after merging with coincident holdout
  // points by OpenEXR's rule (docs/deep-format.md section 5), as the flattener does
  // with matte samples (whose own emission is 0), folded in sorted order.
  double pointShare(const DeepSample& s) const {
    double t = 1.0, alpha = s.a, share = 1.0;
    for (const DeepSample& p : chain) {
      if (!(p.isPoint() && p.z == s.z)) {
        t *= 1.0 - alphaBefore(p, s.z);
        continue;
      }
      foldCoincidentShare(alpha, share, p.a);
    }
    return t * share;
  }
};

// Average of T over [z0, z1) weighted by the opacity density of sample s (its
// own interpolation) on that range; T is smooth between holdout boundaries, so
// the range is cut at every boundary inside it and each part integrated by GL8.
double averageTransmission(const DeepSample& s, double z0, double z1, const Holdout& hold,
                           const std::vector<double>& bounds) {
  const bool log = s.flags.volumetric() && s.a > 0.0f;
  const double u = log ? opticalDepth(std::min(static_cast<double>(s.a), kAlmostOpaque)) : 0.0;
  const double span = static_cast<double>(s.zBack) - s.z;
  if (log && u * (z1 - z0) / span > 30.0) return hold.transmission(z0);  // opaque within the first sliver
  std::vector<double> cuts{z0};
  for (double b : bounds)
    if (b > z0 && b < z1) cuts.push_back(b);
  cuts.push_back(z1);
  const GaussLegendreRule& rule = gaussLegendreRule();
  double num = 0.0, den = 0.0;
  for (size_t i = 0; i + 1 < cuts.size(); ++i) {
    const double a = cuts[i], len = cuts[i + 1] - cuts[i];
    for (int k = kGaussLegendrePoints; k-- > 0;) {  // the rule's nodes decrease: front to back
      const double z = a + rule.node[k] * len;
      const double w = rule.weight[k] * len * (log ? transmissionOfOpticalDepth(u * (z - s.z) / span) : 1.0);
      num += w * hold.transmission(z);
      den += w;
    }
  }
  return den > 0.0 ? num / den : hold.transmission(z0);
}

DeepSample scaled(DeepSample s, double t) {
  s.r = static_cast<float>(s.r * t);
  s.g = static_cast<float>(s.g * t);
  s.b = static_cast<float>(s.b * t);
  s.a = static_cast<float>(s.a * t);
  return s;
}

// The piece of log volume s over [z0, z1). An opaque sample is whole in every
// piece; a transparent one (alpha <= 0) scales its alpha like its colour.
DeepSample logPiece(const DeepSample& s, double z0, double z1) {
  DeepSample p = s;
  p.z = static_cast<float>(z0);
  p.zBack = static_cast<float>(z1);
  if (s.a >= 1.0f) return p;
  const VolumePiece cut = volumePiece(s.a, s.z, s.zBack, z0, z1);
  p = scaled(p, cut.colourScale);
  if (cut.interpolated) p.a = static_cast<float>(cut.alpha);
  return p;
}

struct Counts {
  size_t removed = 0, split = 0;
};

// One output piece of an IN sample: the sample (or a log piece of it) before and
// after the holdout's transmission is applied.
struct Piece {
  DeepSample original;  // unattenuated
  DeepSample cut;       // attenuated by the holdout
  size_t source = 0;    // index of the IN sample it comes from
};

// The additive group (docs/deep-format.md section 5) of each piece, -1 for the others:
// pieces sorted by depth, all covering the same subpixels, so the groups are the
// contract's (coincident additive pieces join one, their weights summed).
std::vector<int> additiveGroups(const std::vector<Piece>& pieces) {
  std::vector<int> group(pieces.size(), -1);
  int current = -1;
  double filled = 1.0;
  for (size_t k = 0; k < pieces.size(); ++k) {
    const DeepSample& s = pieces[k].original;
    if (!s.flags.additive()) continue;
    const double weight = std::max<double>(s.flags.coverageWeight(), std::clamp(s.a, 0.0f, 1.0f));
    const DeepSample* prev = k > 0 && group[k - 1] >= 0 ? &pieces[k - 1].original : nullptr;
    const bool coincident = prev && prev->z == s.z && prev->zBack == s.zBack &&
                            prev->flags.matte() == s.flags.matte() && prev->flags.hardSurface() == s.flags.hardSurface();
    if (!coincident && (filled >= kAdditiveGroupFull || filled + weight > 1.0 + 1e-9)) ++current, filled = 0.0;
    group[k] = current;
    filled += weight;
  }
  return group;
}

// A sample attenuated by the holdout would also let more of the samples behind
// it through than before. Scale each piece by T / T' over the pieces j lying wholly
// in front of it (T: what they let through with their original alphas a, T': with
// their cut alphas a'), so that a plain flatten of the cut pieces gives each piece
// exactly the contribution it has in the matte (deferred) result. T is the product
// of (1 - a_j) over plain pieces and of 1 - sum a_j over each additive group's
// members, leaving out the piece's own group (a member is beside its group, not
// behind it). Pieces that overlap in depth keep the factor of what lies wholly in
// front of them.
void compensateAttenuation(std::vector<Piece>& pieces) {
  std::stable_sort(pieces.begin(), pieces.end(),
                   [](const Piece& x, const Piece& y) { return sampleDepthLess(x.original, y.original); });
  const std::vector<int> group = additiveGroups(pieces);
  const int groups = group.empty() ? 0 : *std::max_element(group.begin(), group.end()) + 1;
  std::vector<double> cutAlpha(pieces.size()), sumBefore(static_cast<size_t>(groups)), sumAfter(sumBefore.size());
  for (size_t k = 0; k < pieces.size(); ++k) {
    const DeepSample& sk = pieces[k].original;
    double before = 1.0, after = 1.0;
    std::fill(sumBefore.begin(), sumBefore.end(), 0.0);
    std::fill(sumAfter.begin(), sumAfter.end(), 0.0);
    for (size_t j = 0; j < k; ++j) {
      const DeepSample& sj = pieces[j].original;
      const double back = sj.isPoint() ? sj.z : sj.zBack;
      const bool whollyInFront = sj.isPoint() ? back < sk.z : back <= sk.z;
      if (!whollyInFront || (group[j] >= 0 && group[j] == group[k])) continue;
      if (group[j] >= 0) {
        sumBefore[static_cast<size_t>(group[j])] += sj.a;
        sumAfter[static_cast<size_t>(group[j])] += cutAlpha[j];
      } else {
        before *= 1.0 - sj.a;
        after *= 1.0 - cutAlpha[j];
      }
    }
    for (size_t g = 0; g < sumBefore.size(); ++g) {
      before *= std::max(0.0, 1.0 - sumBefore[g]);
      after *= std::max(0.0, 1.0 - sumAfter[g]);
    }
    if (after > 0.0 && before < after) pieces[k].cut = scaled(pieces[k].cut, before / after);
    cutAlpha[k] = pieces[k].cut.a;
  }
}

void cutPixel(ConstPixelRef in, const DeepSample* hold, size_t holdCount, PixelWork& out, Counts& counts) {
  // Subpixels are grouped by the holdout samples AND the IN samples covering
  // them, so that within a group every piece covers every subpixel and the
  // attenuation compensation above is exact per subpixel.
  std::map<std::pair<std::vector<uint32_t>, std::vector<uint32_t>>, uint64_t> groups;
  for (int bit = 0; bit < SubpixelMask::kBits; ++bit) {
    std::pair<std::vector<uint32_t>, std::vector<uint32_t>> key;
    for (size_t h = 0; h < holdCount; ++h)
      if (hold[h].mask.covers(bit)) key.first.push_back(static_cast<uint32_t>(h));
    for (size_t j = 0; j < in.count; ++j)
      if (in.samples[j].mask.covers(bit)) key.second.push_back(static_cast<uint32_t>(j));
    groups[key] |= uint64_t{1} << bit;
  }
  for (const auto& [key, bits] : groups) {
    const std::vector<uint32_t>& members = key.first;
    Holdout holdout{hold, members};
    std::vector<double> bounds;
    for (uint32_t h : members) {
      bounds.push_back(hold[h].z);
      if (!hold[h].isPoint()) bounds.push_back(hold[h].zBack);
    }
    std::sort(bounds.begin(), bounds.end());
    std::vector<Piece> pieces;
    for (uint32_t j : key.second) {
      const DeepSample& s = in.samples[j];
      if (members.empty()) {
        pieces.push_back({s, s, j});
      } else if (s.isPoint()) {
        pieces.push_back({s, scaled(s, holdout.pointShare(s)), j});
      } else if (s.flags.hardSurface() || s.flags.additive()) {
        pieces.push_back({s, scaled(s, averageTransmission(s, s.z, s.zBack, holdout, bounds)), j});
      } else {
        std::vector<double> cuts{s.z};
        for (double b : bounds)
          if (b > s.z && b < s.zBack && b > cuts.back()) cuts.push_back(b);
        cuts.push_back(s.zBack);
        if (cuts.size() > 2) ++counts.split;
        for (size_t i = 0; i + 1 < cuts.size(); ++i) {
          const DeepSample piece = logPiece(s, cuts[i], cuts[i + 1]);
          pieces.push_back({piece, scaled(piece, averageTransmission(s, cuts[i], cuts[i + 1], holdout, bounds)), j});
        }
      }
    }
    if (!members.empty()) compensateAttenuation(pieces);
    for (Piece& piece : pieces) {
      const DeepSample& s = in.samples[piece.source];
      DeepSample& p = piece.cut;
      const bool wasEmpty = s.a == 0.0f && s.r == 0.0f && s.g == 0.0f && s.b == 0.0f;
      if (!wasEmpty && p.a == 0.0f && p.r == 0.0f && p.g == 0.0f && p.b == 0.0f) {
        ++counts.removed;
        continue;
      }
      if (bits != ~uint64_t{0}) p.mask = SubpixelMask(bits);
      out.push(p, in.extras + piece.source * in.extraCount, in.ids + piece.source * in.idCount);
    }
  }
  out.sort();
}

}  // namespace

DeepImage markMatte(const DeepImage& holdout) {
  DeepImage out = holdout;
  bool additive = false;
  for (DeepSample& s : out.allSamples()) {
    s.flags = s.flags.withMatte(true);
    additive = additive || s.flags.additive();
  }
  if (additive) {
    // The image's own additive groups would take the holdout's in (groups form over every
    // additive sample of a subpixel): the holdout's become plain "over" chains (AdditiveChain).
    sortSamples(out, "holdout");
    std::vector<PixelWork> work(out.pixelCount(),
                                PixelWork(out.layout().extraChannels.size(), out.layout().idChannels.size()));
    tbb::parallel_for(size_t{0}, out.pixelCount(),
                      [&](size_t i) { additiveGroupsAsChains(std::as_const(out).pixel(i), work[i]); });
    out = assemble(out, work);
  }
  blackenMattes(out);  // written black, colour kept for `matte --clear` (OpenDCX adds a matte's colour)
  return out;
}

DeepImage holdoutImage(const DeepImage& image, const DeepImage& holdout, HoldoutMode mode, HoldoutStats* stats,
                       bool remapIds) {
  HoldoutStats local;
  local.inputSamples = image.totalSamples();
  DeepImage out;
  if (mode == HoldoutMode::kMatte) {
    const DeepImage matte = markMatte(holdout);
    MergeOptions mergeOptions;
    mergeOptions.remapIds = remapIds;
    MergeStats mergeStats;
    out = mergeImages({&image, &matte}, mergeOptions, {"image", "holdout"}, &mergeStats);
    local.remappedIds = std::move(mergeStats.remappedIds);
  } else {
    DeepImage sortedHoldout = holdout;
    sortSamples(sortedHoldout, "holdout");
    DeepImage sortedImage = image;
    sortSamples(sortedImage, "image");
    std::vector<PixelWork> work(image.pixelCount(),
                                PixelWork(image.layout().extraChannels.size(), image.layout().idChannels.size()));
    std::vector<Counts> counts(image.pixelCount());
    const Box2i& w = image.dataWindow();
    tbb::parallel_for(size_t{0}, image.pixelCount(), [&](size_t i) {
      const int x = w.minX + static_cast<int>(i % static_cast<size_t>(image.width()));
      const int y = w.minY + static_cast<int>(i / static_cast<size_t>(image.width()));
      const ConstPixelRef in = std::as_const(sortedImage).pixel(i);
      if (!sortedHoldout.dataWindow().contains(x, y) || sortedHoldout.sampleCount(x, y) == 0) {
        work[i].pushPixel(in);
        return;
      }
      const ConstPixelRef h = std::as_const(sortedHoldout).pixel(x, y);
      cutPixel(in, h.samples, h.count, work[i], counts[i]);
    });
    out = assemble(image, work);
    for (const Counts& c : counts) {
      local.removedSamples += c.removed;
      local.splitSamples += c.split;
    }
    out.setTidy(image.tidy() && isNonOverlapping(out));
  }
  local.outputSamples = out.totalSamples();
  if (stats) *stats = local;
  return out;
}

}  // namespace deepref::deep
