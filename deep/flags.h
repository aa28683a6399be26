// Sample flags (the `deepmeta.flags` channel): how a sample interpolates over
// its depth range, whether it holds out, and its partial-coverage weight.
// Stored in files as the float of the integer value; read as uint32(floor(v)).
#pragma once

#include <cmath>
#include <cstdint>

namespace deepref::deep {

class SampleFlags {
 public:
  static constexpr uint32_t kHardSurface = 0x01;  ///< linear interpolation over [Z, ZBack]
  static constexpr uint32_t kMatte = 0x02;        ///< holds out; contributes no colour or alpha
  static constexpr uint32_t kAdditive = 0x04;     ///< coincident additive samples sum
  static constexpr uint32_t kCoverageMask = 0xFF00;  ///< partial coverage count c, weight c/256
  static constexpr int kCoverageShift = 8;
  static constexpr uint32_t kKnownBits = kHardSurface | kMatte | kAdditive | kCoverageMask;

  constexpr SampleFlags() = default;
  constexpr explicit SampleFlags(uint32_t bits) : bits_(bits) {}

  /// Decodes a stored channel value: (uint32)floor(v); NaN, negative or huge values give 0.
  static SampleFlags fromFloat(float v) {
    if (!(v >= 0.0f) || v >= 4294967296.0f) return SampleFlags(0);
    return SampleFlags(static_cast<uint32_t>(std::floor(v)));
  }
  /// The channel value: the float of the integer (exact for every value below 2^24).
  float toFloat() const { return static_cast<float>(bits_); }

  constexpr uint32_t bits() const { return bits_; }
  constexpr bool hardSurface() const { return bits_ & kHardSurface; }
  constexpr bool volumetric() const { return !hardSurface(); }
  constexpr bool matte() const { return bits_ & kMatte; }
  constexpr bool additive() const { return bits_ & kAdditive; }
  /// Partial-coverage count c in 0..255 (0 = none).
  constexpr int coverageCount() const { return static_cast<int>((bits_ & kCoverageMask) >> kCoverageShift); }
  /// Partial-coverage weight c/256, or 1 when no count is set.
  constexpr float coverageWeight() const {
    return coverageCount() == 0 ? 1.0f : static_cast<float>(coverageCount()) / 256.0f;
  }

  constexpr SampleFlags withHardSurface(bool on) const { return set(kHardSurface, on); }
  constexpr SampleFlags withMatte(bool on) const { return set(kMatte, on); }
  constexpr SampleFlags withAdditive(bool on) const { return set(kAdditive, on); }
  /// Sets the partial-coverage count (clamped to 0..255) and the ADDITIVE bit with it (count 0 clears both).
  constexpr SampleFlags withCoverageCount(int count) const {
    const uint32_t c = static_cast<uint32_t>(count < 0 ? 0 : (count > 255 ? 255 : count));
    const uint32_t cleared = bits_ & ~(kCoverageMask | kAdditive);
    return SampleFlags(c == 0 ? cleared : cleared | kAdditive | (c << kCoverageShift));
  }

  constexpr bool operator==(SampleFlags o) const { return bits_ == o.bits_; }
  constexpr bool operator!=(SampleFlags o) const { return bits_ != o.bits_; }

 private:
  constexpr SampleFlags set(uint32_t bit, bool on) const {
    return SampleFlags(on ? (bits_ | bit) : (bits_ & ~bit));
  }
  uint32_t bits_ = 0;
};

}  // namespace deepref::deep
