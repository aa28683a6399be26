// libFuzzer target: the deep EXR reader (deep::exr::readDeep, which also reads
// the header as readDeepInfo does) on arbitrary bytes.
#include <cstddef>
#include <cstdint>

#include "common/error.h"
#include "deep/exr/deep_exr.h"
#include "fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  deepref::fuzz::MemoryFile file(data, size);
  try {
    const deepref::deep::DeepImage image = deepref::deep::exr::readDeep(file.path());
    (void)image.totalSamples();
  } catch (const deepref::Error&) {
    // rejected cleanly
  }
  return 0;
}
