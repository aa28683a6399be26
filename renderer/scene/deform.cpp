// Deformation on the CPU, before any BVH is built or any mesh diced: morph targets
// (glTF 2.0 section 3.7.2.2: base + sum of weight * delta, for positions and normals)
// and skins (section 3.7.3: the sum over influences of weight * jointWorld(t) *
// inverseBind, applied to the morphed vertex; normals by the inverse transpose).
// Morph weights animate with LINEAR, STEP and CUBICSPLINE as node channels do.
#include <algorithm>
#include <cmath>

#include "renderer/scene/scene.h"

namespace deepref::renderer {
namespace {

/// The weights of `c` at time `t`, clamped to the first and last keys (Appendix C).
std::vector<float> sampleWeights(const WeightChannel& c, float t) {
  const size_t keys = c.times.size(), n = c.count;
  const bool cubic = c.interpolation == Interpolation::kCubicSpline;
  auto value = [&](size_t key, size_t i) { return cubic ? c.values[(key * 3 + 1) * n + i] : c.values[key * n + i]; };
  std::vector<float> out(n);
  if (keys == 1 || t <= c.times.front() || t >= c.times.back()) {
    const size_t key = keys == 1 || t <= c.times.front() ? 0 : keys - 1;
    for (size_t i = 0; i < n; ++i) out[i] = value(key, i);
    return out;
  }
  const size_t k1 = size_t(std::upper_bound(c.times.begin(), c.times.end(), t) - c.times.begin());
  const size_t k = k1 - 1;
  const float td = c.times[k1] - c.times[k];
  const float u = (t - c.times[k]) / td, u2 = u * u, u3 = u2 * u;
  for (size_t i = 0; i < n; ++i) {
    switch (c.interpolation) {
      case Interpolation::kStep: out[i] = value(k, i); break;
      case Interpolation::kLinear: out[i] = value(k, i) + (value(k1, i) - value(k, i)) * u; break;
      case Interpolation::kCubicSpline: {
        const float bk = c.values[(k * 3 + 2) * n + i], ak1 = c.values[(k1 * 3 + 0) * n + i];
        out[i] = (2 * u3 - 3 * u2 + 1) * value(k, i) + td * (u3 - 2 * u2 + u) * bk +
                 (-2 * u3 + 3 * u2) * value(k1, i) + td * (u3 - u2) * ak1;
        break;
      }
    }
  }
  return out;
}

void applyMorph(const Mesh& mesh, const std::vector<float>& weights, std::vector<glm::vec3>& p,
                std::vector<glm::vec3>& n) {
  for (size_t t = 0; t < mesh.morphTargets.size() && t < weights.size(); ++t) {
    const float w = weights[t];
    if (w == 0.0f) continue;
    const MorphTarget& target = mesh.morphTargets[t];
    for (size_t v = 0; v < target.positions.size() && v < p.size(); ++v) p[v] += w * target.positions[v];
    for (size_t v = 0; v < target.normals.size() && v < n.size(); ++v) n[v] += w * target.normals[v];
  }
}

void applySkin(const Scene& scene, const Skin& skin, const Mesh& mesh, float t, std::vector<glm::vec3>& p,
               std::vector<glm::vec3>& n) {
  std::vector<glm::mat4> joint(skin.joints.size());
  for (size_t j = 0; j < skin.joints.size(); ++j)
    joint[j] = scene.worldTransform(skin.joints[j], t) * skin.inverseBindMatrices[j];
  const size_t k = size_t(mesh.influences);
  for (size_t v = 0; v < p.size(); ++v) {
    glm::mat4 m(0.0f);
    for (size_t i = 0; i < k; ++i) {
      const float w = mesh.skinWeights[v * k + i];
      if (w != 0.0f) m += w * joint[mesh.skinJoints[v * k + i]];
    }
    p[v] = glm::vec3(m * glm::vec4(p[v], 1.0f));
    if (v < n.size()) n[v] = glm::transpose(glm::inverse(glm::mat3(m))) * n[v];
  }
}

bool weightsAnimated(const Scene& scene, const Instance& inst) {
  return inst.node >= 0 && !scene.nodes[size_t(inst.node)].weightAnimation.times.empty();
}

}  // namespace

bool Scene::deforms(const Instance& inst) const {
  if (inst.mesh < 0 || size_t(inst.mesh) >= meshes.size()) return false;
  return inst.skin >= 0 || !meshes[size_t(inst.mesh)].morphTargets.empty();
}

bool Scene::deformsOverTime(const Instance& inst) const {
  if (!deforms(inst)) return false;
  if (!meshes[size_t(inst.mesh)].morphTargets.empty() && weightsAnimated(*this, inst)) return true;
  if (inst.skin < 0) return false;
  for (int j : skins[size_t(inst.skin)].joints)
    if (isAnimated(j)) return true;
  return false;
}

std::vector<float> Scene::morphWeights(const Instance& inst, float t) const {
  const Mesh& mesh = meshes.at(size_t(inst.mesh));
  std::vector<float> w = mesh.morphWeights;
  if (inst.node >= 0) {
    const Node& node = nodes[size_t(inst.node)];
    if (!node.weights.empty()) w = node.weights;
    if (!node.weightAnimation.times.empty()) w = sampleWeights(node.weightAnimation, t);
  }
  w.resize(mesh.morphTargets.size(), 0.0f);
  return w;
}

void Scene::deformedVertices(const Instance& inst, float t, std::vector<glm::vec3>& positions,
                             std::vector<glm::vec3>& normals) const {
  const Mesh& mesh = meshes.at(size_t(inst.mesh));
  positions = mesh.positions;
  normals = mesh.normals;
  if (!mesh.morphTargets.empty()) applyMorph(mesh, morphWeights(inst, t), positions, normals);
  if (inst.skin >= 0) applySkin(*this, skins.at(size_t(inst.skin)), mesh, t, positions, normals);
  for (glm::vec3& nv : normals) {
    const float len = glm::length(nv);
    if (len > 0.0f && std::isfinite(len)) nv /= len;
  }
}

namespace {

/// `mesh` (a copy of the instance's source) posed at `t`, and at `segments` + 1 times over the shutter when `blur`.
void poseMesh(const Scene& scene, const Instance& inst, glm::vec2 shutter, int segments, bool blur, Mesh& mesh) {
  scene.deformedVertices(inst, shutter.x, mesh.positions, mesh.normals);
  if (blur) {
    mesh.motionPositions.resize(size_t(segments) + 1);
    mesh.motionNormals.resize(mesh.normals.empty() ? 0 : size_t(segments) + 1);
    for (int s = 0; s <= segments; ++s) {
      const float t = s == 0 ? shutter.x : shutter.x + (shutter.y - shutter.x) * (float(s) / float(segments));
      std::vector<glm::vec3> p, n;
      scene.deformedVertices(inst, t, p, n);
      mesh.motionPositions[size_t(s)] = std::move(p);
      if (!mesh.normals.empty()) mesh.motionNormals[size_t(s)] = std::move(n);
    }
  }
  mesh.morphTargets.clear();
  mesh.morphWeights.clear();
  mesh.influences = 0;
  mesh.skinJoints.clear();
  mesh.skinWeights.clear();
}

}  // namespace

Scene posedScene(const Scene& scene, float t) { return posedScene(scene, glm::vec2(t, t), 1); }

Scene posedScene(const Scene& scene, glm::vec2 shutter, int segments) {
  Scene posed = scene;
  std::vector<char> replaced(scene.meshes.size(), 0);
  for (Instance& inst : posed.instances) {
    if (!scene.deforms(inst)) continue;
    replaced[size_t(inst.mesh)] = 1;
    Mesh mesh = scene.meshes[size_t(inst.mesh)];
    const bool moves = shutter.y > shutter.x && segments >= 1 && scene.deformsOverTime(inst);
    const bool blur = moves && !mesh.subdivision.enabled;
    if (moves && !blur)
      posed.warnings.push_back("mesh '" + mesh.name + "' deforms but is subdivided: diced once at shutter open, "
                               "without deformation motion blur");
    poseMesh(scene, inst, shutter, segments, blur, mesh);
    if (inst.skin >= 0) inst.node = -1;  // glTF: a skinned mesh's node transform is ignored
    inst.skin = -1;
    inst.mesh = int(posed.meshes.size());
    posed.meshes.push_back(std::move(mesh));
  }
  // A source mesh that posed copies replaced everywhere is not diced (nor warned about as unplaced).
  std::vector<char> used(posed.meshes.size(), 0);
  for (const Instance& inst : posed.instances)
    if (inst.mesh >= 0) used[size_t(inst.mesh)] = 1;
  for (size_t m = 0; m < scene.meshes.size(); ++m)
    if (replaced[m] && !used[m]) posed.meshes[m].subdivision.enabled = false;
  return posed;
}

}  // namespace deepref::renderer
