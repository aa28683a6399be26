// The 8x8 subpixel mask of a deep sample (DigiPro 2015, OpenDCX 2.2.2).
// Bit = sy*8 + sx with sx counted from the left and sy from the BOTTOM of the
// pixel, so bit 0 is the lower-left subpixel and bit 63 the upper-right one.
// In files the mask is two FLOAT channels holding the raw bit patterns of its
// low and high 32-bit words; those floats are often NaN, -0 or denormal and
// must never be converted, only copied (see docs/deep-format.md, section 2).
#pragma once

#include <cstdint>
#include <cstring>

namespace deepref::deep {

class SubpixelMask {
 public:
  static constexpr int kSize = 8;       ///< subpixels per side
  static constexpr int kBits = 64;      ///< subpixels per pixel

  constexpr SubpixelMask() = default;
  constexpr explicit SubpixelMask(uint64_t bits) : bits_(bits) {}

  static constexpr SubpixelMask full() { return SubpixelMask(~uint64_t{0}); }
  static constexpr SubpixelMask empty() { return SubpixelMask(0); }

  /// The bit index of subpixel (sx, sy); sx from the left, sy from the bottom, both in [0,8).
  static constexpr int bitIndex(int sx, int sy) { return sy * kSize + sx; }

  /// The mask with the single subpixel (sx, sy) set (sy counted from the bottom).
  static constexpr SubpixelMask cell(int sx, int sy) {
    return SubpixelMask(uint64_t{1} << bitIndex(sx, sy));
  }

  /// The subpixel containing raster-space position (fx, fy) in [0,1)^2 inside
  /// the pixel, y pointing DOWN (as image rows do): sx = floor(8fx), sy = 7 - floor(8fy).
  static SubpixelMask fromRasterPosition(float fx, float fy);

  /// Builds a mask from its two file words: lo = bits 0..31 (deepabuf.sp1), hi = bits 32..63 (sp2).
  static constexpr SubpixelMask fromWords(uint32_t lo, uint32_t hi) {
    return SubpixelMask((uint64_t{hi} << 32) | lo);
  }
  /// Builds a mask from the two channel values exactly as stored (raw bit patterns).
  static SubpixelMask fromFloats(float sp1, float sp2) {
    return fromWords(floatBits(sp1), floatBits(sp2));
  }

  constexpr uint64_t bits() const { return bits_; }
  constexpr uint32_t lowWord() const { return static_cast<uint32_t>(bits_); }
  constexpr uint32_t highWord() const { return static_cast<uint32_t>(bits_ >> 32); }
  /// The float whose bit pattern is the low word (deepabuf.sp1). Copy it, never compute with it.
  float sp1() const { return bitsFloat(lowWord()); }
  /// The float whose bit pattern is the high word (deepabuf.sp2).
  float sp2() const { return bitsFloat(highWord()); }

  constexpr bool test(int bit) const { return (bits_ >> bit) & 1u; }
  constexpr bool test(int sx, int sy) const { return test(bitIndex(sx, sy)); }
  /// True if the sample covers subpixel `bit`: the bit is set, or the mask is
  /// empty (all bits off = a legacy sample that covers every subpixel).
  constexpr bool covers(int bit) const { return bits_ == 0 || test(bit); }

  constexpr bool isFull() const { return bits_ == ~uint64_t{0}; }
  constexpr bool isEmpty() const { return bits_ == 0; }
  /// True if the sample covers every subpixel (full, or empty = legacy).
  constexpr bool coversAll() const { return isFull() || isEmpty(); }

  /// Number of bits set.
  int count() const { return __builtin_popcountll(bits_); }
  /// Fraction of the pixel covered: count/64, and 1 for an empty (legacy) mask.
  float coverage() const { return isEmpty() ? 1.0f : static_cast<float>(count()) / kBits; }

  constexpr SubpixelMask operator|(SubpixelMask o) const { return SubpixelMask(bits_ | o.bits_); }
  constexpr SubpixelMask operator&(SubpixelMask o) const { return SubpixelMask(bits_ & o.bits_); }
  constexpr SubpixelMask operator~() const { return SubpixelMask(~bits_); }
  SubpixelMask& operator|=(SubpixelMask o) { bits_ |= o.bits_; return *this; }
  SubpixelMask& operator&=(SubpixelMask o) { bits_ &= o.bits_; return *this; }
  constexpr bool operator==(SubpixelMask o) const { return bits_ == o.bits_; }
  constexpr bool operator!=(SubpixelMask o) const { return bits_ != o.bits_; }

  static uint32_t floatBits(float f) { uint32_t u; std::memcpy(&u, &f, sizeof u); return u; }
  static float bitsFloat(uint32_t u) { float f; std::memcpy(&f, &u, sizeof f); return f; }

 private:
  uint64_t bits_ = 0;
};

/// Well-known masks of the contract's test vectors.
inline constexpr SubpixelMask kLeftHalfMask{0x0F0F0F0F0F0F0F0Full};   ///< the four left columns
inline constexpr SubpixelMask kRightHalfMask{0xF0F0F0F0F0F0F0F0ull};  ///< the four right columns

}  // namespace deepref::deep
