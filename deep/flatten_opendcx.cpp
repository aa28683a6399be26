// What OpenDCX 2.2.2 shows: DeepPixel::flatten(Mask_RGBA, out, INTERP_AUTO), reproduced from
// its documented behaviour (docs/flattening.md section 9, docs/deep-format.md section 7). Written for deepref; no OpenDCX code is included. The arithmetic follows
// OpenDCX's precision (float accumulators, double where it interpolates linearly) so that the
// result agrees with dcxflat to about 1e-7. Quirks kept on purpose:
//  - hard/hard and volume/hard overlaps: four fixed steps per depth section, each an
//    alpha-weighted average of the pieces, composited "under";
//  - samples are ordered by (Z, coverage count, ZBack) as the C++ library's std::sort does
//    for up to 16 samples, so coincident samples composite in stored order (sortAsOpenDcx);
//  - a whole matte sample adds its stored colour (only its alpha is cut out);
//  - ADDITIVE / partial-coverage samples add at the visibility held since the last update,
//    which happens when the accumulated weight reaches 1 - FLT_EPSILON;
//  - alpha overshoot correction; per-subpixel ZBack is +inf; subpixels with alpha below
//    FLT_EPSILON are dropped before averaging.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <set>
#include <vector>

#include "deep/flatten.h"

namespace deepref::deep {

namespace {

constexpr float kEpsF = std::numeric_limits<float>::epsilon();
constexpr double kEpsD = std::numeric_limits<double>::epsilon();
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kMaxF = std::numeric_limits<float>::max();
constexpr uint64_t kFull = ~uint64_t{0};
constexpr uint32_t kHard = 0x1, kMatte = 0x2, kAdditive = 0x4, kCountBits = 0xFF00;

/// Colour with the opacities OpenDCX carries while flattening (R, G, B, A, cut-out alpha,
/// subpixel coverage).
struct Chans {
  float r = 0, g = 0, b = 0, a = 0, cut = 0, sp = 0;
  template <class F> void forEach(F f) { f(r); f(g); f(b); f(a); f(cut); f(sp); }
  void add(const Chans& o) { r += o.r; g += o.g; b += o.b; a += o.a; cut += o.cut; sp += o.sp; }
  void scale(float s) { r *= s; g *= s; b *= s; a *= s; cut *= s; sp *= s; }
};

struct Accum {
  Chans c;
  float vis = 1.0f, zf = kInf, zb = -kInf;
};

struct Seg {
  float zf, zb;
  uint32_t flags;
  uint64_t mask;
  float r, g, b, a;
  bool hard() const { return flags & kHard; }
  bool matte() const { return flags & kMatte; }
  bool additive() const { return flags & kAdditive; }
  bool partial() const { return (flags & kCountBits) != 0; }
  uint32_t count() const {
    const uint32_t c = flags & kCountBits;
    return (c == 0 && additive()) ? 256u : (c >> 8);
  }
  float weight() const { return static_cast<float>(count()) / 256.0f; }
  bool thin() const { return zb <= zf; }
  bool fullCoverage() const { return mask == 0 || mask == kFull; }
  bool enabled(uint64_t spmask) const { return mask == 0 || (mask & spmask) != 0; }
  /// The sample's channels with its metadata (coverage weight, cut-out alpha).
  Chans withMeta() const { return {r, g, b, a, matte() ? 0.0f : a, partial() ? weight() : 1.0f}; }
};

struct PixelState {
  std::vector<Seg> segs;  // sorted
  std::vector<Seg> sortBuffer;  // sortAsOpenDcx's, reused
  bool overlaps = false, allFull = false, legacy = false;
};

/// "A under B": composites A at the held visibility, correcting an alpha overshoot.
void compositeUnder(Accum& B, float zf, float zb, uint32_t surfaceFlags, const Chans& A, float aAlpha, float aCut,
                    float aSp) {
  float viz = B.vis;
  if (viz < kEpsF) return;
  float ba = B.c.a + aAlpha * viz;
  float bsp = B.c.sp + aSp * viz;
  if (ba > 1.0f) {
    const float correction = (aAlpha - B.c.a - (aAlpha * viz) + 1.0f) / aAlpha;
    ba = 1.0f;
    viz *= correction;
  }
  const float bcut = B.c.cut + aCut * viz;
  B.c.r += A.r * viz;
  B.c.g += A.g * viz;
  B.c.b += A.b * viz;
  B.c.cut = bcut;
  if (surfaceFlags & kAdditive) {
    if (aSp > 0.0f && aSp < 1.0f && bsp >= 1.0f - kEpsF) {
      B.vis = 1.0f - ba;
      bsp = 0.0f;
    }
  } else {
    B.vis = 1.0f - ba;
    if (bsp >= 1.0f - kEpsF) bsp = 1.0f;
  }
  if (ba >= kEpsF) {
    if (zf > 0.0f) B.zf = std::min(zf, B.zf);
    if (zb > 0.0f) B.zb = std::max(zb, B.zb);
  }
  B.c.a = ba;
  B.c.sp = bsp;
}

void compositeUnder(Accum& B, float zf, float zb, uint32_t surfaceFlags, const Chans& A) {
  compositeUnder(B, zf, zb, surfaceFlags, A, A.a, A.cut, A.sp);
}

/// A whole sample, as stored.
void compositeWhole(Accum& B, const Seg& s) {
  const Chans raw{s.r, s.g, s.b, s.a, 0.0f, 0.0f};
  compositeUnder(B, s.zf, s.zb, s.flags & 0xFF, raw, s.a, s.matte() ? 0.0f : s.a, s.partial() ? s.weight() : 1.0f);
}

void interpolateLog(const Chans& in, float t, bool opacitiesOnly, Chans& out) {
  auto apply = [&](auto f) {
    if (opacitiesOnly) { f(out.a, in.a); f(out.sp, in.sp); }
    else { f(out.r, in.r); f(out.g, in.g); f(out.b, in.b); f(out.a, in.a); f(out.cut, in.cut); f(out.sp, in.sp); }
  };
  if (t < kEpsF) { apply([](float& o, float) { o = 0.0f; }); return; }
  if (t >= 1.0f || in.a >= 1.0f) { apply([](float& o, float i) { o = i; }); return; }
  if (in.a <= kEpsF) { apply([t](float& o, float i) { o = i * t; }); return; }
  const float ain = in.a;
  const float aout = static_cast<float>(-std::expm1(t * std::log1p(-ain)));
  const float w = aout / ain;
  apply([w](float& o, float i) { o = i * w; });
  out.a = aout;
}

void interpolateLin(const Chans& in, float t, bool opacitiesOnly, Chans& out) {
  auto apply = [&](auto f) {
    if (opacitiesOnly) { f(out.a, in.a); f(out.sp, in.sp); }
    else { f(out.r, in.r); f(out.g, in.g); f(out.b, in.b); f(out.a, in.a); f(out.cut, in.cut); f(out.sp, in.sp); }
  };
  if (t < kEpsF) apply([](float& o, float) { o = 0.0f; });
  else if (t < 1.0f) apply([t](float& o, float i) { o = i * t; });
  else apply([](float& o, float i) { o = i; });
}

/// Volumetric log merge of A into B (every channel but alpha is merged the same way).
void mergeLog(const Chans& A, Chans& B) {
  const float bAlpha = B.a, aAlpha = A.a;
  const float merged = (bAlpha + aAlpha) - (bAlpha * aAlpha);
  if (bAlpha >= 1.0f && aAlpha >= 1.0f) {
    B.r = (B.r + A.r) / 2.0f; B.g = (B.g + A.g) / 2.0f; B.b = (B.b + A.b) / 2.0f;
    B.cut = (B.cut + A.cut) / 2.0f; B.sp = (B.sp + A.sp) / 2.0f;
  } else if (bAlpha >= 1.0f) {
  } else if (aAlpha >= 1.0f) {
    B = A;
  } else {
    const float u1 = static_cast<float>(-std::log1p(-bAlpha));
    const float v1 = (u1 < bAlpha * kMaxF) ? u1 / bAlpha : 1.0f;
    const float u2 = static_cast<float>(-std::log1p(-aAlpha));
    const float v2 = (u2 < aAlpha * kMaxF) ? u2 / aAlpha : 1.0f;
    const float u = u1 + u2;
    const bool norm = u > 1.0f || merged < u * kMaxF;
    auto mix = [&](float& b, float a) { b = norm ? (b * v1 + a * v2) * (merged / u) : b * v1 + a * v2; };
    mix(B.r, A.r); mix(B.g, A.g); mix(B.b, A.b); mix(B.cut, A.cut); mix(B.sp, A.sp);
    if (B.sp >= 1.0f - kEpsF) B.sp = 1.0f;
  }
  B.a = merged;
}

/// The piece of a hard (or additive) sample between Zf and Zb, "un-undered" from its front part.
Chans extractLin(const Seg& s, double zf, double zb) {
  Chans out = s.withMeta();
  const double segZf = s.zf;
  const double inv = 1.0 / (static_cast<double>(s.zb) - segZf);
  const double tf = (zf - segZf) * inv, tb = (zb - segZf) * inv;
  const double aa = out.a, asp = out.sp, ba = aa * tf;
  const bool direct = s.additive() || ba <= 0.0;
  if (s.matte()) {
    out = Chans{};
    out.sp = 1.0f;
    if (direct) {
      out.a = static_cast<float>(aa * tb - aa * tf);
      out.sp = s.partial() ? static_cast<float>(asp * tb - asp * tf) : 1.0f;
    } else if (ba < 1.0) {
      out.a = static_cast<float>((aa * tb - aa * tf) / (1.0 - ba));
    } else {
      out.a = 0.0f;
    }
    return out;
  }
  if (direct) {
    out.forEach([&](float& v) { v = static_cast<float>(v * tb - v * tf); });
    out.a = static_cast<float>(aa * tb - aa * tf);
    out.sp = s.partial() ? static_cast<float>(asp * tb - asp * tf) : 1.0f;
  } else if (ba < 1.0) {
    const double iba = 1.0 / (1.0 - ba);
    out.forEach([&](float& v) { v = static_cast<float>((v * tb - v * tf) * iba); });
    out.a = static_cast<float>((aa * tb - aa * tf) * iba);
    out.sp = 1.0f;
  } else {
    out = Chans{};
    out.sp = 1.0f;
  }
  out.cut = out.a;
  return out;
}

Chans extractLog(const Seg& s, double zf, double zb) {
  Chans out = s.withMeta();
  const float t = static_cast<float>((zb - zf) / (s.zb - s.zf));
  interpolateLog(out, t, false, out);
  if (s.matte()) {
    const float a = out.a, sp = out.sp;
    out = Chans{};
    out.a = a;
    out.sp = sp;
  } else {
    out.cut = out.a;
  }
  if (!s.partial()) out.sp = 1.0f;
  return out;
}

Chans extract(const Seg& s, double zf, double zb) { return s.hard() ? extractLin(s, zf, zb) : extractLog(s, zf, zb); }

bool overlapsFor(const PixelState& px, uint64_t spmask) {
  if (spmask == kFull || px.allFull || px.legacy) return px.overlaps;
  float prevF = -kInf, prevB = -kInf;
  for (const Seg& s : px.segs) {
    if (!s.enabled(spmask)) continue;
    if (s.zf < prevF || s.zb < prevF || s.zf < prevB || s.zb < prevB) return true;
    prevF = s.zf;
    prevB = s.zb;
  }
  return false;
}

Accum freshAccum() {
  Accum out;
  out.c = Chans{};
  return out;
}

void finishAlpha(Accum& out) { out.c.a = (out.c.cut >= 1.0f - kEpsF) ? 1.0f : out.c.cut; }

Accum flattenNoOverlaps(const PixelState& px, uint64_t spmask) {
  Accum out = freshAccum();
  if (px.segs.empty()) {
    out.zb = kInf;
    return out;
  }
  const bool useMasks = !px.legacy && !px.allFull;
  for (const Seg& s : px.segs) {
    if (useMasks && !s.enabled(spmask)) continue;
    compositeWhole(out, s);
    if (out.c.a >= 1.0f - kEpsF) break;
  }
  if (out.zb < 0.0f) out.zb = kInf;
  finishAlpha(out);
  return out;
}

struct Edge {
  float depth;
  uint32_t segment;
  int type;  // -1 thin, 0 front, 1 back
  bool operator<(const Edge& o) const {
    if (depth < o.depth) return true;
    if (depth > o.depth) return false;
    if (segment < o.segment) return true;
    if (segment > o.segment) return false;
    return type < o.type;
  }
};

std::vector<Edge> buildEdges(const PixelState& px, uint64_t spmask) {
  std::vector<Edge> edges;
  const bool useMasks = !px.legacy && !px.allFull;
  for (uint32_t j = 0; j < px.segs.size(); ++j) {
    const Seg& s = px.segs[j];
    if (useMasks && !s.enabled(spmask)) continue;
    if (std::isinf(s.zf) && std::isinf(s.zb)) continue;
    if (s.thin()) {
      edges.push_back({s.zf, j, -1});
    } else {
      edges.push_back({s.zf, j, 0});
      edges.push_back({s.zb, j, 1});
    }
  }
  std::sort(edges.begin(), edges.end());
  return edges;
}

/// OpenDCX's DeepSegment depth clamp for a section [zf, zb].
void clampSection(float& zf, float& zb) {
  zf = zf <= zb ? zf : zb;
  if (zf < kEpsF) {
    zf = zb;
    if (zf < kEpsF) zf = zb = kEpsF;
  }
}

/// Only volumes (and additive pieces) open: log merge, additive pieces summed beside it.
void sectionAllLog(const PixelState& px, const std::set<uint32_t>& active, float zf, float zb, Accum& out) {
  const double thick = static_cast<double>(zb) - static_cast<double>(zf);
  Chans merged{}, additive{}, section{};
  int mergedCount = 0, additiveCount = 0;
  for (uint32_t index : active) {
    const Seg& s = px.segs[index];
    const Chans col = s.withMeta();
    const double segThick = static_cast<double>(s.zb) - static_cast<double>(s.zf);
    const float t = static_cast<float>(segThick < kEpsD ? 1.0 : thick / segThick);
    if (s.additive() || s.partial()) {
      if (s.matte()) {
        section = Chans{};
        interpolateLin(col, t, true, section);
      } else {
        interpolateLin(col, t, false, section);
        section.cut = section.a;
      }
      ++additiveCount;
      additive.add(section);
      if (additive.sp >= 1.0f - kEpsF) {
        mergeLog(additive, merged);
        additive = Chans{};
      }
    } else {
      if (s.matte()) {
        section = Chans{};
        interpolateLog(col, t, true, section);
      } else {
        interpolateLog(col, t, false, section);
        section.cut = section.a;
      }
      section.sp = 1.0f;
      mergeLog(section, merged);
      ++mergedCount;
    }
  }
  if (mergedCount > 0) compositeUnder(out, zf, zb, 0, merged);
  if (additiveCount > 0) compositeUnder(out, zf, zb, kAdditive, additive);
}

/// Hard and volume (or several hard) samples open: four steps, alpha-weighted average per step.
void sectionSteps(const PixelState& px, const std::set<uint32_t>& active, float sectionZf, float sectionZb,
                  Accum& out) {
  constexpr int kPoints = 5;
  const double zf0 = sectionZf, thick = static_cast<double>(sectionZb) - zf0;
  const double step = thick / static_cast<double>(kPoints - 1);
  double prev = zf0;
  for (int k = 1; k < kPoints; ++k) {
    const double zf = prev, zb = zf0 + static_cast<double>(k) * step;
    prev = zb;
    Chans merged{}, additive{};
    float accumAlpha = 0.0f;
    int mergedCount = 0, additiveCount = 0;
    for (uint32_t index : active) {
      const Seg& s = px.segs[index];
      if (s.additive() || s.partial()) {
        additive.add(extractLin(s, zf, zb));
        ++additiveCount;
      } else {
        Chans section = extract(s, zf, zb);
        const float a = section.a;
        section.scale(a);
        merged.add(section);
        accumAlpha += a;
        ++mergedCount;
      }
    }
    if (mergedCount > 0) {
      if (accumAlpha > 0.0001f) merged.forEach([accumAlpha](float& v) { v /= accumAlpha; });
      compositeUnder(out, static_cast<float>(zf), static_cast<float>(zb), 0, merged);
    }
    if (additiveCount > 0) compositeUnder(out, static_cast<float>(zf), static_cast<float>(zb), kAdditive, additive);
    if (out.c.a >= 1.0f - kEpsF) {
      out.c.a = 1.0f;
      break;
    }
  }
}

struct EdgeWalk {
  std::set<uint32_t> active;
  int nLog = 0, nLin = 0;
};

/// Updates the open set for edge j; true when the sample is composited whole at once.
bool openOrClose(const PixelState& px, const std::vector<Edge>& edges, size_t j, EdgeWalk& walk) {
  const Edge& e = edges[j];
  const Seg& s = px.segs[e.segment];
  if (e.type == 0) {
    (s.hard() ? walk.nLin : walk.nLog) += 1;
    if (walk.active.empty() && j + 1 < edges.size() && edges[j + 1].segment == e.segment && edges[j + 1].type == 1)
      return true;
    walk.active.insert(e.segment);
    return false;
  }
  if (e.type == 1) {
    walk.active.erase(e.segment);
    (s.hard() ? walk.nLin : walk.nLog) -= 1;
    return false;
  }
  return true;
}

Accum flattenOverlapping(const PixelState& px, uint64_t spmask) {
  Accum out = freshAccum();
  const std::vector<Edge> edges = buildEdges(px, spmask);
  if (edges.empty()) {
    out.zb = kInf;
    return out;
  }
  EdgeWalk walk;
  for (size_t j = 0; j < edges.size(); ++j) {
    const Seg& s0 = px.segs[edges[j].segment];
    if (openOrClose(px, edges, j, walk)) {
      compositeWhole(out, s0);
      if (out.c.a >= 1.0f - kEpsF) {
        finishAlpha(out);
        return out;
      }
    }
    if (walk.active.empty()) continue;
    float zf = edges[j].depth, zb = edges[j + 1].depth;
    clampSection(zf, zb);
    if (!s0.hard() && (zb - zf) < kEpsF) continue;
    if (walk.nLog > 0 && walk.nLin == 0) {
      sectionAllLog(px, walk.active, zf, zb, out);
    } else if (walk.nLog == 0 && walk.nLin == 1) {
      const Seg& only = px.segs[*walk.active.begin()];
      compositeUnder(out, only.zf, only.zb, only.flags & 0xFF, extractLin(only, zf, zb));
    } else {
      sectionSteps(px, walk.active, zf, zb, out);
    }
    if (out.c.a >= 1.0f - kEpsF) break;
  }
  if (out.zb < 0.0f) out.zb = kInf;
  finishAlpha(out);
  return out;
}

/// OpenDCX's comparison of two samples: by Z, then coverage count, then ZBack. It is not a
/// strict weak order: at equal Z a sample of higher count and nearer ZBack is "before" the
/// other and the other "before" it. Nothing is before a sample at Z = -inf, and a sample at
/// Z = ZBack = +inf of count 256 is before nothing (the sentinels of sortAsOpenDcx).
bool openDcxBefore(const Seg& x, const Seg& y) {
  if (x.zf < y.zf) return true;
  if (x.zf > y.zf) return false;
  if (x.count() < y.count()) return true;
  return x.zb < y.zb;
}

/// The order OpenDCX gives a pixel's samples: the C++ library's std::sort with OpenDCX's
/// comparison, as OpenDCX runs it. Where that comparison contradicts itself, std::sort's
/// scans can run past either end of the range (in OpenDCX they then read whatever memory
/// lies there). Here the range sits in `buffer` between two sentinels that end every scan,
/// a low one that nothing is before and a high one that is before nothing, so the result is
/// OpenDCX's wherever OpenDCX stays inside its array, and memory-safe everywhere. Up to 16
/// samples std::sort is an insertion sort, which puts coincident samples in stored order.
void sortAsOpenDcx(std::vector<Seg>& segs, std::vector<Seg>& buffer) {
  Seg low{}, high{};
  low.zf = low.zb = -kInf;
  high.zf = high.zb = kInf;
  high.flags = kAdditive;  // count 256, the highest
  buffer.clear();
  buffer.push_back(low);
  buffer.insert(buffer.end(), segs.begin(), segs.end());
  buffer.push_back(high);
  std::sort(buffer.begin() + 1, buffer.end() - 1, openDcxBefore);
  std::copy(buffer.begin() + 1, buffer.end() - 1, segs.begin());
}

/// Reads the samples as OpenDCX's DeepImageInputTile does, sorts them and gathers the
/// pixel-wide overlap and coverage state.
void prepare(const DeepSample* samples, size_t count, PixelState& px) {
  px.segs.clear();
  for (size_t i = 0; i < count; ++i) {
    const DeepSample& d = samples[i];
    if (d.z < 0.0f || std::isnan(d.z)) continue;
    Seg s{d.z, d.zBack, d.flags.bits(), d.mask.bits(), d.r, d.g, d.b, d.a};
    if (std::isnan(s.zb) || s.zb < s.zf) s.zb = s.zf;
    px.segs.push_back(s);
  }
  sortAsOpenDcx(px.segs, px.sortBuffer);
  px.overlaps = false;
  if (px.segs.empty()) {
    px.allFull = true;  // OpenDCX: the OR of no masks is zero coverage
    px.legacy = true;
    return;
  }
  uint64_t orMask = 0, andMask = kFull;
  uint32_t orFlags = 0, andFlags = ~uint32_t{0};
  for (size_t i = 0; i < px.segs.size(); ++i) {
    const Seg& s = px.segs[i];
    if (i > 0) {
      const Seg& p = px.segs[i - 1];
      if (s.zf < p.zf || s.zb < p.zf || s.zf < p.zb || s.zb < p.zb) px.overlaps = true;
    }
    const uint64_t m = s.fullCoverage() ? kFull : s.mask;
    orMask |= m;
    andMask &= m;
    orFlags |= s.flags;
    andFlags &= s.flags;
  }
  px.allFull = andMask == kFull || orMask == 0;
  px.legacy = orMask == 0 && (andFlags & kHard) == 0 && (orFlags & kHard) == 0;
}

Accum flattenPass(const PixelState& px, uint64_t spmask) {
  return overlapsFor(px, spmask) ? flattenOverlapping(px, spmask) : flattenNoOverlaps(px, spmask);
}

}  // namespace

OpenDcxPixel flattenPixelOpenDcx(const DeepSample* samples, size_t count) {
  thread_local PixelState px;
  prepare(samples, count, px);
  OpenDcxPixel result;
  if (px.allFull || px.legacy) {
    const Accum a = flattenPass(px, kFull);
    result = {a.c.r, a.c.g, a.c.b, a.c.a, a.zf, a.zb};
    return result;
  }
  float sum[4] = {0.0f, 0.0f, 0.0f, 0.0f};
  float front = kInf;
  for (int bit = 0; bit < SubpixelMask::kBits; ++bit) {
    const Accum a = flattenPass(px, uint64_t{1} << bit);
    if (a.c.a < kEpsF) continue;
    sum[0] += a.c.r;
    sum[1] += a.c.g;
    sum[2] += a.c.b;
    sum[3] += a.c.a;
    if (a.zf < kInf) front = std::min(front, a.zf);  // the nearest front of the most covered depths
  }
  const float n = static_cast<float>(SubpixelMask::kBits);
  result = {sum[0] / n, sum[1] / n, sum[2] / n, sum[3] / n, front, kInf};
  return result;
}

const char* openDcxDepartureName(OpenDcxDeparture d) {
  switch (d) {
    case OpenDcxDeparture::kNone: return "none";
    case OpenDcxDeparture::kMatteColour: return "matte colour";
    case OpenDcxDeparture::kCoincidentOrder: return "coincident order";
    case OpenDcxDeparture::kOverlap: return "overlap approximation";
    case OpenDcxDeparture::kAdditive: return "additive rule";
  }
  return "?";
}

OpenDcxDeparture openDcxDeparture(const DeepSample* samples, size_t count) {
  bool matteColour = false, coincident = false, overlap = false, additive = false;
  for (size_t i = 0; i < count; ++i) {
    const DeepSample& x = samples[i];
    if (std::isnan(x.z) || x.z < 0.0f) continue;
    const uint32_t fx = x.flags.bits();
    matteColour = matteColour || ((fx & kMatte) && (x.r != 0.0f || x.g != 0.0f || x.b != 0.0f));
    additive = additive || (fx & (kAdditive | kCountBits));
    const float xb = std::isnan(x.zBack) || x.zBack < x.z ? x.z : x.zBack;
    for (size_t j = i + 1; j < count; ++j) {
      const DeepSample& y = samples[j];
      if (std::isnan(y.z) || y.z < 0.0f) continue;
      const uint64_t mx = x.mask.bits() == 0 ? kFull : x.mask.bits(), my = y.mask.bits() == 0 ? kFull : y.mask.bits();
      if ((mx & my) == 0) continue;
      const uint32_t fy = y.flags.bits();
      const float yb = std::isnan(y.zBack) || y.zBack < y.z ? y.z : y.zBack;
      const bool eitherAdditive = (fx | fy) & (kAdditive | kCountBits);
      if (x.z == y.z && xb == yb && !eitherAdditive) coincident = true;
      const bool thick = xb > x.z && yb > y.z;
      if (thick && x.z < yb && y.z < xb && ((fx | fy) & kHard)) overlap = true;
    }
  }
  if (matteColour) return OpenDcxDeparture::kMatteColour;
  if (coincident) return OpenDcxDeparture::kCoincidentOrder;
  if (overlap) return OpenDcxDeparture::kOverlap;
  if (additive) return OpenDcxDeparture::kAdditive;
  return OpenDcxDeparture::kNone;
}

}  // namespace deepref::deep
