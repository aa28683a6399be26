// Writes a small deep file whose names are hostile markup, for the explorer's
// escaping test (tests/explore_browser_test.py): an id channel and an AOV
// channel with tags and quotes in their names, id-manifest names and a header
// attribute that would run script if a page inserted them as HTML. With
// --large, a 300x300 image of 5 samples per pixel instead, for the size guard.
// usage: explore_hostile_file [--large] OUT.exr
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "deep/exr/deep_exr.h"
#include "deep/image.h"

using namespace deepref::deep;

int main(int argc, char** argv) {
  const bool large = argc == 3 && std::string(argv[1]) == "--large";
  if (argc != 2 && !large) {
    std::fprintf(stderr, "usage: explore_hostile_file [--large] OUT.exr\n");
    return 2;
  }
  try {
    if (large) {
      std::vector<DeepSample> samples(5);
      for (size_t i = 0; i < samples.size(); ++i) {
        samples[i].z = samples[i].zBack = 1.0f + static_cast<float>(i);
        samples[i].g = samples[i].a = 0.2f;
      }
      const std::vector<std::vector<DeepSample>> pixels(300 * 300, samples);
      exr::writeDeep(argv[2], DeepImage::fromPixels(Box2i::fromSize(300, 300), pixels));
      return 0;
    }
    const std::string idChannel = "id<img src=x onerror=\"window.__pwned=3\">";
    const std::string aovChannel = "aov'<b>\"q\"</b>.X";
    ChannelLayout layout;
    layout.extraChannels = {aovChannel};
    layout.idChannels = {idChannel};
    DeepSample front;
    front.z = front.zBack = 1.0f;
    front.r = 0.5f, front.a = 0.5f;
    front.flags = SampleFlags(SampleFlags::kHardSurface);
    DeepSample back = front;
    back.z = 2.0f, back.zBack = 3.0f, back.r = 0.0f, back.b = 0.25f, back.a = 0.5f;
    back.flags = SampleFlags(0);
    DeepImage image = DeepImage::fromPixels(Box2i::fromSize(2, 1), {{front, back}, {front}}, layout);
    // pixel 0: ids 7 and 8; pixel 1: id 7
    image.allIds() = {7, 8, 7};
    image.allExtras() = {0.25f, 0.75f, 0.5f};
    image.idManifest()[idChannel] = {{7, "<script>window.__pwned=1</script>"},
                                     {8, "\"quoted\" 'single' & <img src=x onerror=\"window.__pwned=2\">"}};
    image.attributes()["note<script>window.__pwned=4</script>"] = "value \"with\" 'quotes' & </dd><i>tags</i>";
    exr::writeDeep(argv[1], image);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "explore_hostile_file: %s\n", e.what());
    return 1;
  }
  return 0;
}
