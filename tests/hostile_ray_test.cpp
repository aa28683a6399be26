// The last guards before Embree (issue 18): a ray Embree's own check would
// reject (its assertion 'all(valid, ray.valid())' aborts the process) is
// refused as deepref::Error by the accelerator, and the camera refuses the
// lens and positions that would make one.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "common/error.h"
#include "renderer/accel/accel.h"
#include "renderer/camera.h"
#include "renderer/scene/scene.h"

using namespace deepref;
using namespace deepref::renderer;

namespace {

const std::vector<glm::vec3> kSquare = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
const std::vector<uint32_t> kTriangles = {0, 1, 2, 0, 2, 3};

struct OneSquare {
  Accel accel{1};
  OneSquare() {
    AccelMesh m;
    m.name = "square";
    m.positions = kSquare.data();
    m.vertexCount = kSquare.size();
    m.indices = kTriangles.data();
    m.faceCount = 2;
    accel.addInstance(accel.addMesh(m), {glm::mat4(1.0f)});
    accel.commit();
  }
};

class Opaque : public HitClassifier {
 public:
  HitKind classify(const AccelHit&) const override { return HitKind::kOpaque; }
};

}  // namespace

TEST(HostileRay, AcceleratorRefusesRaysEmbreeWouldAssertOn) {
  OneSquare scene;
  AccelHit hit;
  AccelRay good;
  good.origin = {0, 0, 5};
  EXPECT_TRUE(scene.accel.closestHit(good, hit));  // the base case hits
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<AccelRay> bad(6, good);
  bad[0].origin.x = 1.9e18f;   // beyond Embree's FLT_LARGE (1.844e18)
  bad[1].origin.y = inf;
  bad[2].direction.z = -2e18f;
  bad[3].direction.x = nan;
  bad[4].tnear = nan;
  bad[5].tfar = nan;
  Opaque opaque;
  std::vector<AccelHit> hits;
  for (size_t i = 0; i < bad.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_THROW(scene.accel.closestHit(bad[i], hit), Error);
    EXPECT_THROW(scene.accel.allHits(bad[i], opaque, hits), Error);
  }
  // Just inside the limit: accepted (and misses the square).
  AccelRay edge = good;
  edge.origin.x = 1.8e18f;
  EXPECT_FALSE(scene.accel.closestHit(edge, hit));
}

TEST(HostileRay, CameraRefusesTinyFocusDistanceHugeApertureAndFarPositions) {
  Scene scene;
  Camera c;
  c.name = "cam";
  c.transform = glm::mat4(1.0f);
  EXPECT_NO_THROW(CameraModel(scene, c, 8, 8, {0, 0}));
  Camera tinyFocus = c;
  tinyFocus.apertureRadius = 0.1f;
  tinyFocus.focusDistance = 1e-20f;  // lens offset / 1e-20 overflowed the ray direction
  EXPECT_THROW(CameraModel(scene, tinyFocus, 8, 8, {0, 0}), Error);
  Camera hugeAperture = c;
  hugeAperture.apertureRadius = 1e7f;
  hugeAperture.focusDistance = 1.0f;
  EXPECT_THROW(CameraModel(scene, hugeAperture, 8, 8, {0, 0}), Error);
  Camera far = c;
  far.transform[3] = glm::vec4(1.8e18f, 0.0f, 0.0f, 1.0f);
  try {
    CameraModel model(scene, far, 8, 8, {0, 0});
    ADD_FAILURE() << "a camera at 1.8e18 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera 'cam': its position is beyond the world-size limit"),
              std::string::npos)
        << e.what();
  }
}
