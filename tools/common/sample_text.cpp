#include "tools/common/sample_text.h"

#include <iomanip>
#include <sstream>

namespace deepref::cli {

std::string hexWord(uint64_t v, int digits) {
  std::ostringstream out;
  out << "0x" << std::hex << std::uppercase << std::setw(digits) << std::setfill('0') << v;
  return out.str();
}

std::string flagsText(deep::SampleFlags f) {
  std::string text = f.hardSurface() ? "hard surface" : "volumetric";
  if (f.matte()) text += ", matte";
  if (f.additive()) text += ", additive";
  if (f.coverageCount() > 0) {
    std::ostringstream w;
    w << (f.additive() ? " weight " : ", weight ") << f.coverageWeight() << " (" << f.coverageCount() << "/256)";
    text += w.str();
  }
  if (f.bits() & ~deep::SampleFlags::kKnownBits)
    text += ", unknown bits " + hexWord(f.bits() & ~deep::SampleFlags::kKnownBits, 8);
  std::ostringstream value;
  value << " (flags " << f.bits() << ")";
  return text + value.str();
}

std::string inspectNumber(float v) {
  std::ostringstream out;
  out << std::setprecision(kInspectPrecision) << v;
  return out.str();
}

}  // namespace deepref::cli
