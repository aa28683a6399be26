// objectIdHash: the object id of a name, by OpenEXR's MurmurHash3 (deep_exr.h).
#include <OpenEXR/ImfIDManifest.h>

#include "deep/exr/deep_exr.h"

namespace deepref::deep::exr {

static_assert(sizeof(unsigned int) == sizeof(uint32_t), "Imf::IDManifest::MurmurHash32 returns 32 bits");

uint32_t objectIdHash(const std::string& name) {
  return static_cast<uint32_t>(Imf::IDManifest::MurmurHash32(name));
}

}  // namespace deepref::deep::exr
