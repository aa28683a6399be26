#pragma once
// The project's 32-bit integer finaliser, shared by everything that hashes its
// way to a deterministic random number (the sampler's strata and jitter, the
// displacement noise's lattice), so results do not depend on threads or order.
#include <cstdint>

namespace deepref {

/// "lowbias32" (Chris Wellons' hash prospector): good avalanche, cheap.
inline uint32_t mix32(uint32_t h) {
  h ^= h >> 16;
  h *= 0x7feb352dU;
  h ^= h >> 15;
  h *= 0x846ca68bU;
  h ^= h >> 16;
  return h;
}

}  // namespace deepref
