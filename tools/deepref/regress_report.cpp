#include "tools/deepref/regress_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "tools/common/png.h"
#include "tools/deepref/raster.h"

namespace deepref::cli {

namespace {

constexpr int kTile = 128, kGap = 8, kLabelWidth = 200, kRowHeight = kTile + 2 * kGap;
constexpr double kSheetDiffWhite = 0.5;  // difference shown as white on the contact sheet

std::string verdict(const RegressCase& c) { return !c.error.empty() ? "ERROR" : (c.agrees ? "agrees" : "DIFFERS"); }

std::string fixed(double v) {
  char b[32];
  std::snprintf(b, sizeof b, (v != 0.0 && std::fabs(v) < 1e-4) ? "%.2e" : "%.6f", v);
  return b;
}

// A box-filtered (or integer-zoomed) copy of `image`'s R, G, B, A fitting a kTile square.
deep::FlatImage thumbnail(const deep::FlatImage& image, int& zoom) {
  const int w = image.width(), h = image.height();
  zoom = 1;
  if (w == 0 || h == 0) return deep::FlatImage(deep::Box2i::fromSize(1, 1), deep::Box2i::fromSize(1, 1), {"R", "G", "B", "A"});
  const int longest = std::max(w, h);
  if (longest <= kTile) {
    zoom = std::max(1, kTile / longest);
    return image;
  }
  const int tw = std::max(1, w * kTile / longest), th = std::max(1, h * kTile / longest);
  deep::FlatImage t(deep::Box2i::fromSize(tw, th), deep::Box2i::fromSize(tw, th), {"R", "G", "B", "A"});
  int src[4];
  for (int c = 0; c < 4; ++c) src[c] = image.channelIndex(std::string(1, "RGBA"[c]));
  for (int y = 0; y < th; ++y)
    for (int x = 0; x < tw; ++x) {
      const int x0 = x * w / tw, x1 = std::max(x0 + 1, (x + 1) * w / tw);
      const int y0 = y * h / th, y1 = std::max(y0 + 1, (y + 1) * h / th);
      double sum[4] = {0, 0, 0, 0};
      for (int yy = y0; yy < y1; ++yy)
        for (int xx = x0; xx < x1; ++xx)
          for (int c = 0; c < 4; ++c)
            if (src[c] >= 0)
              sum[c] += image.at(image.dataWindow.minX + xx, image.dataWindow.minY + yy, static_cast<size_t>(src[c]));
      const double n = static_cast<double>((x1 - x0) * (y1 - y0));
      for (int c = 0; c < 4; ++c) t.at(x, y, static_cast<size_t>(c)) = static_cast<float>(sum[c] / n);
      if (src[3] < 0) t.at(x, y, 3) = 1.0f;  // no alpha: opaque
    }
  return t;
}

// The difference image as RGB heat (no alpha), same windows as the summary's.
deep::FlatImage differenceRgb(const deep::CompareSummary& s) {
  const deep::FlatImage& d = s.difference;
  deep::FlatImage out(d.dataWindow, d.displayWindow, {"R", "G", "B"});
  for (int y = d.dataWindow.minY; y <= d.dataWindow.maxY; ++y)
    for (int x = d.dataWindow.minX; x <= d.dataWindow.maxX; ++x) {
      const std::array<uint8_t, 3> c = heatColor(static_cast<float>(d.at(x, y, 0) / kSheetDiffWhite));
      for (int k = 0; k < 3; ++k) {  // back to linear so that blit's sRGB encoding restores the ramp
        const float v = c[k] / 255.0f;
        out.at(x, y, static_cast<size_t>(k)) = v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
      }
    }
  return out;
}

}  // namespace

std::string regressTable(const std::vector<RegressCase>& cases, double threshold) {
  std::ostringstream out;
  char line[256];
  std::snprintf(line, sizeof line, "%-20s %14s %14s %14s  %s\n", "case", "max abs diff", "mean abs diff", "worst pixel",
                "verdict");
  out << line;
  for (const RegressCase& c : cases) {
    std::string worst = "-";
    if (c.error.empty() && c.summary.maxAbs > 0)
      worst = "(" + std::to_string(c.summary.worstX) + "," + std::to_string(c.summary.worstY) + ") " + c.summary.worstChannel;
    std::snprintf(line, sizeof line, "%-20s %14s %14s %14s  %s\n", c.name.c_str(),
                  c.error.empty() ? fixed(c.summary.maxAbs).c_str() : "-",
                  c.error.empty() ? fixed(c.summary.meanAbs).c_str() : "-", worst.c_str(), verdict(c).c_str());
    out << line;
  }
  size_t agree = 0;
  for (const RegressCase& c : cases) agree += c.agrees ? 1 : 0;
  out << agree << " of " << cases.size() << " cases agree within " << threshold << "\n";
  return out.str();
}

void writeRegressMarkdown(const std::string& path, const std::string& compositor, const std::string& suite,
                          const std::vector<RegressCase>& cases, double threshold, const std::string& sheetName) {
  std::ostringstream md;
  md << "# deepref regress report\n\n"
     << "- suite: `" << suite << "`\n- compositor: `" << compositor << "`\n"
     << "- reference: deepref's exact masked flattener (docs/deep-format.md section 5)\n"
     << "- compared: R, G, B, A over the data window (both must have the same); a case agrees when every difference is at most "
     << threshold << "\n- contact sheet: [" << sheetName << "](" << sheetName << ") (ours | theirs | |difference|, white = "
     << kSheetDiffWhite << ")\n\n"
     << "| case | max abs diff | mean abs diff | worst pixel | ours RGBA there | theirs RGBA there | verdict |\n"
     << "|---|---|---|---|---|---|---|\n";
  for (const RegressCase& c : cases) {
    md << "| " << c.name << " | ";
    if (!c.error.empty()) {
      md << "- | - | - | - | - | ERROR: " << c.error << " |\n";
      continue;
    }
    auto rgba = [](const float* v) {
      char b[96];
      std::snprintf(b, sizeof b, "(%.4f, %.4f, %.4f, %.4f)", v[0], v[1], v[2], v[3]);
      return std::string(b);
    };
    md << fixed(c.summary.maxAbs) << " | " << fixed(c.summary.meanAbs) << " | ";
    if (c.summary.maxAbs > 0)
      md << "(" << c.summary.worstX << ", " << c.summary.worstY << ") " << c.summary.worstChannel << " | "
         << rgba(c.oursAtWorst) << " | " << rgba(c.theirsAtWorst);
    else
      md << "- | - | -";
    md << " | " << verdict(c) << " |\n";
  }
  md << "\nCase descriptions:\n\n";
  for (const RegressCase& c : cases) md << "- **" << c.name << "**: " << c.description << " (`" << c.input << "`)\n";
  AtomicOutputFile file(path);
  {
    std::ofstream out(file.tempPath());
    out << md.str();
    if (!out) throw Error(path + ": cannot write the report");
  }
  file.commit();
}

void writeContactSheet(const std::string& path, const std::vector<RegressCase>& cases) {
  const int width = kLabelWidth + 3 * (kTile + kGap) + kGap;
  const int height = 24 + static_cast<int>(std::max<size_t>(cases.size(), 1)) * kRowHeight;
  Canvas sheet(width, height, {24, 24, 24});
  const Rgb8 white{235, 235, 235}, red{255, 80, 80};
  const char* heads[] = {"OURS (EXACT)", "THEIRS", "DIFFERENCE"};
  for (int k = 0; k < 3; ++k) sheet.text(kLabelWidth + k * (kTile + kGap), 8, heads[k], 2, white);
  for (size_t i = 0; i < cases.size(); ++i) {
    const RegressCase& c = cases[i];
    const int y = 24 + static_cast<int>(i) * kRowHeight + kGap;
    sheet.text(kGap, y + 8, c.name, 2, white);
    if (!c.error.empty()) {
      sheet.text(kGap, y + 24, "ERROR", 2, red);
      continue;
    }
    sheet.text(kGap, y + 24, "MAX " + shortNumber(c.summary.maxAbs, 4), 2, c.agrees ? white : red);
    sheet.text(kGap, y + 40, "MEAN " + shortNumber(c.summary.meanAbs, 3), 2, white);
    const deep::FlatImage diff = differenceRgb(c.summary);
    const deep::FlatImage* images[] = {&c.ours, &c.theirs, &diff};
    for (int k = 0; k < 3; ++k) {
      int zoom = 1;
      const deep::FlatImage t = thumbnail(*images[k], zoom);
      sheet.blit(kLabelWidth + k * (kTile + kGap), y, t, zoom);
    }
  }
  sheet.save(path);
}

}  // namespace deepref::cli
