#include "deep/compare.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "deep/merge.h"
#include "deep/pixel_work.h"

namespace deepref::deep {

namespace {

// |x - y|, 0 for bit-identical values, infinity when only one is NaN or the difference overflows.
double absDiff(float x, float y) {
  if (std::memcmp(&x, &y, sizeof x) == 0) return 0.0;
  const double d = std::fabs(static_cast<double>(x) - y);
  return std::isnan(d) ? std::numeric_limits<double>::infinity() : d;
}

// Pairs of channel indices (in a, in b) for names both lists have, in a's order, plus the leftovers.
struct Matched {
  std::vector<std::pair<size_t, size_t>> pairs;
  std::vector<std::string> names;
};
Matched matchChannels(const std::vector<std::string>& a, const std::vector<std::string>& b,
                      std::vector<std::string>* onlyA, std::vector<std::string>* onlyB) {
  Matched m;
  for (size_t i = 0; i < a.size(); ++i) {
    const auto it = std::find(b.begin(), b.end(), a[i]);
    if (it == b.end()) {
      if (onlyA) onlyA->push_back(a[i]);
      continue;
    }
    m.pairs.emplace_back(i, static_cast<size_t>(it - b.begin()));
    m.names.push_back(a[i]);
  }
  if (onlyB)
    for (const std::string& n : b)
      if (std::find(a.begin(), a.end(), n) == a.end()) onlyB->push_back(n);
  return m;
}

// Accumulates one pixel's differences into the summary.
struct Accumulator {
  CompareSummary& s;
  const CompareThresholds& t;
  double sum = 0.0;
  size_t values = 0;

  void pixel(int x, int y, double worst, const std::string& channel, bool structural) {
    s.difference.at(x, y, 0) = static_cast<float>(worst);
    s.difference.at(x, y, 1) = structural ? 1.0f : 0.0f;
    if (worst > 0.0 || structural) ++s.differingPixels;
    if (worst > t.warn || structural) ++s.pixelsOverWarn;
    if (worst > t.fail || structural) ++s.pixelsOverFail;
    if (worst > s.maxAbs) {
      s.maxAbs = worst;
      s.worstX = x, s.worstY = y;
      s.worstChannel = channel;
    }
  }
  void finish() { s.meanAbs = values ? sum / static_cast<double>(values) : 0.0; }
};

}  // namespace

Verdict CompareSummary::verdict(const CompareThresholds& t) const {
  if (structural() || maxAbs > t.fail) return Verdict::kFail;
  if (maxAbs > t.warn) return Verdict::kWarn;
  return Verdict::kSame;
}

CompareSummary compareDeep(const DeepImage& a, const DeepImage& b, const CompareThresholds& t) {
  DeepImage sa = a, sb = b;
  sortSamples(sa, "A");
  sortSamples(sb, "B");
  CompareSummary s;
  const Matched extras =
      matchChannels(a.layout().extraChannels, b.layout().extraChannels, &s.onlyInA, &s.onlyInB);
  const Matched ids = matchChannels(a.layout().idChannels, b.layout().idChannels, &s.onlyInA, &s.onlyInB);
  const Box2i window = a.dataWindow().united(b.dataWindow());
  s.difference = FlatImage(window, a.displayWindow().united(b.displayWindow()), {"diff", "structural"});
  s.pixels = static_cast<size_t>(window.width()) * window.height();
  Accumulator acc{s, t};
  static const char* kNames[] = {"R", "G", "B", "A", "Z", "ZBack"};
  for (int y = window.minY; y <= window.maxY; ++y)
    for (int x = window.minX; x <= window.maxX; ++x) {
      const ConstPixelRef pa = sa.dataWindow().contains(x, y) ? std::as_const(sa).pixel(x, y) : ConstPixelRef{};
      const ConstPixelRef pb = sb.dataWindow().contains(x, y) ? std::as_const(sb).pixel(x, y) : ConstPixelRef{};
      double worst = 0.0;
      std::string channel;
      bool structural = pa.count != pb.count;
      if (structural) ++s.countMismatchPixels;
      const size_t n = std::min(pa.count, pb.count);
      for (size_t i = 0; i < n; ++i) {
        const DeepSample &u = pa.samples[i], &v = pb.samples[i];
        const float us[] = {u.r, u.g, u.b, u.a, u.z, u.zBack}, vs[] = {v.r, v.g, v.b, v.a, v.z, v.zBack};
        for (int c = 0; c < 6; ++c) {
          const double d = absDiff(us[c], vs[c]);
          acc.sum += d, ++acc.values;
          if (d > worst) worst = d, channel = kNames[c];
        }
        for (size_t c = 0; c < extras.pairs.size(); ++c) {
          const double d = absDiff(pa.extras[i * pa.extraCount + extras.pairs[c].first],
                                   pb.extras[i * pb.extraCount + extras.pairs[c].second]);
          acc.sum += d, ++acc.values;
          if (d > worst) worst = d, channel = extras.names[c];
        }
        if (u.mask != v.mask) ++s.maskMismatches, structural = true;
        if (u.flags != v.flags) ++s.flagMismatches, structural = true;
        for (const auto& [ia, ib] : ids.pairs)
          if (pa.ids[i * pa.idCount + ia] != pb.ids[i * pb.idCount + ib]) {
            ++s.idMismatches, structural = true;
            break;
          }
      }
      acc.pixel(x, y, worst, channel, structural);
    }
  acc.finish();
  return s;
}

CompareSummary compareFlat(const FlatImage& a, const FlatImage& b, const CompareThresholds& t,
                           const std::vector<std::string>& channels) {
  CompareSummary s;
  Matched m = matchChannels(a.channels, b.channels, &s.onlyInA, &s.onlyInB);
  if (!channels.empty()) {
    Matched chosen;
    for (size_t i = 0; i < m.names.size(); ++i)
      if (std::find(channels.begin(), channels.end(), m.names[i]) != channels.end())
        chosen.pairs.push_back(m.pairs[i]), chosen.names.push_back(m.names[i]);
    m = chosen;
    auto keep = [&](std::vector<std::string>& v) {
      v.erase(std::remove_if(v.begin(), v.end(),
                             [&](const std::string& n) {
                               return std::find(channels.begin(), channels.end(), n) == channels.end();
                             }),
              v.end());
    };
    keep(s.onlyInA);
    keep(s.onlyInB);
  }
  const Box2i window = a.dataWindow.united(b.dataWindow);
  s.difference = FlatImage(window, a.displayWindow.united(b.displayWindow), {"diff", "structural"});
  s.pixels = static_cast<size_t>(window.width()) * window.height();
  Accumulator acc{s, t};
  for (int y = window.minY; y <= window.maxY; ++y)
    for (int x = window.minX; x <= window.maxX; ++x) {
      const bool inA = a.dataWindow.contains(x, y), inB = b.dataWindow.contains(x, y);
      double worst = 0.0;
      std::string channel;
      for (size_t c = 0; c < m.pairs.size(); ++c) {
        const float u = inA ? a.at(x, y, m.pairs[c].first) : 0.0f;
        const float v = inB ? b.at(x, y, m.pairs[c].second) : 0.0f;
        const double d = absDiff(u, v);
        acc.sum += d, ++acc.values;
        if (d > worst) worst = d, channel = m.names[c];
      }
      acc.pixel(x, y, worst, channel, false);
    }
  acc.finish();
  return s;
}

}  // namespace deepref::deep
