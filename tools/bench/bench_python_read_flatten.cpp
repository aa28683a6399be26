// bench_python_read_flatten: the C++ side of tools/bench/bench_python.py. Times
// reading a deep file (deep::exr::readDeep) and flattening it
// (deep::flattenImage, exact) REPEAT times and prints one line per run,
// "read SECONDS flatten SECONDS samples N", writing no file.
//
//   bench_python_read_flatten FILE.exr [REPEAT]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "deep/exr/deep_exr.h"
#include "deep/flatten.h"

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::fprintf(stderr, "usage: bench_python_read_flatten FILE.exr [REPEAT]\n");
    return 2;
  }
  const int repeat = argc == 3 ? std::atoi(argv[2]) : 1;
  try {
    using Clock = std::chrono::steady_clock;
    for (int i = 0; i < repeat; ++i) {
      const Clock::time_point t0 = Clock::now();
      const deepref::deep::DeepImage image = deepref::deep::exr::readDeep(argv[1]);
      const Clock::time_point t1 = Clock::now();
      const deepref::deep::FlatImage flat = deepref::deep::flattenImage(image);
      const Clock::time_point t2 = Clock::now();
      std::printf("read %.6f flatten %.6f samples %zu pixels %zu\n", std::chrono::duration<double>(t1 - t0).count(),
                  std::chrono::duration<double>(t2 - t1).count(), image.totalSamples(), flat.data.size() / 5);
      std::fflush(stdout);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_python_read_flatten: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
