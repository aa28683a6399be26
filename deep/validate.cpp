// validate(): one pass over every pixel, reporting each broken invariant with
// the values that break it (see deep/validate.h for the rules).
#include "deep/validate.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <string>

namespace deepref::deep {
namespace {

class Reporter {
 public:
  Reporter(ValidationReport& report, size_t maxIssues) : report_(report), maxIssues_(maxIssues) {}

  /// Records one issue at pixel (x, y), sample `sample` (-1: the pixel).
  void add(int x, int y, int sample, const std::string& what) {
    ++report_.issueCount;
    if (report_.issues.size() >= maxIssues_) return;
    std::ostringstream text;
    text << "pixel (" << x << "," << y << ")";
    if (sample >= 0) text << " sample " << sample;
    text << ": " << what;
    report_.issues.push_back({x, y, sample, text.str()});
  }

 private:
  ValidationReport& report_;
  size_t maxIssues_;
};

std::string number(double v) {
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

std::string hex(uint64_t v) {
  std::ostringstream s;
  s << "0x" << std::hex << v;
  return s.str();
}

void checkSample(const DeepSample& s, int x, int y, int index, Reporter& out) {
  const struct { const char* name; float value; } values[] = {
      {"R", s.r}, {"G", s.g}, {"B", s.b}, {"A", s.a}, {"Z", s.z}, {"ZBack", s.zBack}};
  for (const auto& v : values)
    if (!std::isfinite(v.value)) out.add(x, y, index, std::string(v.name) + " " + number(v.value) + " is not finite");
  if (std::isfinite(s.a) && (s.a < 0.0f || s.a > 1.0f))
    out.add(x, y, index, "alpha " + number(s.a) + " outside [0,1]");
  if (std::isfinite(s.z) && std::isfinite(s.zBack) && s.zBack < s.z)
    out.add(x, y, index, "zBack " + number(s.zBack) + " < z " + number(s.z) + " (a point has zBack == z)");
  const uint32_t unknown = s.flags.bits() & ~SampleFlags::kKnownBits;
  if (unknown != 0)
    out.add(x, y, index, "flags " + hex(s.flags.bits()) + " have unknown bits " + hex(unknown));
  if (s.flags.coverageCount() != 0 && !s.flags.additive())
    out.add(x, y, index, "flags " + hex(s.flags.bits()) + ": coverage count " +
                             std::to_string(s.flags.coverageCount()) + " without the additive bit 0x4");
}

/// Tidy pixels: sorted by (z, zBack), and per subpixel no sample starting
/// before the end of an earlier one.
void checkTidy(const ConstPixelRef& p, int x, int y, Reporter& out) {
  double end[SubpixelMask::kBits];
  for (double& e : end) e = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < p.count; ++i) {
    const DeepSample& s = p.samples[i];
    if (std::isnan(s.z) || std::isnan(s.zBack)) continue;
    const bool unsorted = i > 0 && sampleDepthLess(s, p.samples[i - 1]);
    if (unsorted) {
      const DeepSample& prev = p.samples[i - 1];
      out.add(x, y, static_cast<int>(i), "not sorted: (z, zBack) (" + number(s.z) + ", " + number(s.zBack) +
                                             ") after (" + number(prev.z) + ", " + number(prev.zBack) +
                                             ") in a tidy image");
    }
    const double back = s.isPoint() ? s.z : s.zBack;
    double worst = -std::numeric_limits<double>::infinity();
    for (int bit = 0; bit < SubpixelMask::kBits; ++bit) {
      if (!s.mask.covers(bit)) continue;
      if (end[bit] > worst) worst = end[bit];
      if (back > end[bit]) end[bit] = back;
    }
    if (!unsorted && worst > s.z)  // an unsorted sample is reported once, as unsorted
      out.add(x, y, static_cast<int>(i), "overlaps an earlier sample: z " + number(s.z) +
                                             " < its zBack " + number(worst) + " in a shared subpixel of a tidy image");
  }
}

}  // namespace

ValidationReport validate(const DeepImage& image, size_t maxIssues) {
  ValidationReport report;
  Reporter out(report, maxIssues);
  const Box2i& window = image.dataWindow();
  for (int y = window.minY; y <= window.maxY; ++y) {
    for (int x = window.minX; x <= window.maxX; ++x) {
      const ConstPixelRef p = image.pixel(x, y);
      for (size_t i = 0; i < p.count; ++i) checkSample(p.samples[i], x, y, static_cast<int>(i), out);
      if (image.tidy()) checkTidy(p, x, y, out);
    }
  }
  return report;
}

}  // namespace deepref::deep
