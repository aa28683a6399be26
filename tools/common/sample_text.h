// How deep samples read as text: the words, hex and number formats that
// `deepref inspect` prints and `deepref explore` writes into its pages, kept in
// one place so that the two cannot disagree on a single character.
#pragma once

#include <cstdint>
#include <string>

#include "deep/flags.h"

namespace deepref::cli {

/// "0x" then `digits` upper-case hex digits of v, zero-padded: hexWord(10, 8) = "0x0000000A".
std::string hexWord(uint64_t v, int digits);

/// A sample's flags in words, as inspect prints them:
/// "hard surface, matte, additive weight 0.5 (128/256) (flags 32775)".
std::string flagsText(deep::SampleFlags f);

/// Precision of every number inspect prints (std::setprecision, default float format).
inline constexpr int kInspectPrecision = 9;

/// A float as inspect prints it: ostream << v at kInspectPrecision ("0.5", "inf", "1e-07").
std::string inspectNumber(float v);

}  // namespace deepref::cli
