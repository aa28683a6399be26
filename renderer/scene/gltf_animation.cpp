// glTF animations to Scene node channels: one animation is played (the loader
// option picks which); its translation, rotation and scale channels become
// AnimationChannels on their nodes, its morph-weight channels WeightChannels. Keyframe times must be finite, increasing, and match the outputs.
#include <string>

#include "renderer/scene/gltf_context.h"

namespace deepref::renderer::gltf {
namespace {

constexpr int kByte = TINYGLTF_COMPONENT_TYPE_BYTE;
constexpr int kUByte = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
constexpr int kShort = TINYGLTF_COMPONENT_TYPE_SHORT;
constexpr int kUShort = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
constexpr int kFloat = TINYGLTF_COMPONENT_TYPE_FLOAT;

const AccessorRule kTimes{"animation input", {TINYGLTF_TYPE_SCALAR}, {kFloat}, {}, {}};
const AccessorRule kVec3Output{"translation/scale output", {TINYGLTF_TYPE_VEC3}, {kFloat}, {}, {}};
const AccessorRule kWeightsOutput{"weights output", {TINYGLTF_TYPE_SCALAR}, {kFloat},
                                  {kByte, kUByte, kShort, kUShort}, {}};
const AccessorRule kRotationOutput{"rotation output", {TINYGLTF_TYPE_VEC4}, {kFloat},
                                   {kByte, kUByte, kShort, kUShort}, {}};

Interpolation interpolationOf(const Context& ctx, const tinygltf::AnimationSampler& s, const std::string& who) {
  if (s.interpolation == "LINEAR") return Interpolation::kLinear;
  if (s.interpolation == "STEP") return Interpolation::kStep;
  if (s.interpolation == "CUBICSPLINE") return Interpolation::kCubicSpline;
  ctx.fail(who + ": unknown interpolation '" + s.interpolation + "'");
}

std::vector<float> readTimes(const Context& ctx, int input, const std::string& who) {
  std::vector<float> times = readFloatAccessor(ctx, input, kTimes).values;
  for (size_t k = 1; k < times.size(); ++k)
    if (!(times[k] > times[k - 1]))
      ctx.fail("accessor " + std::to_string(input) + ": keyframe times are not strictly increasing at key " +
               std::to_string(k) + " (" + who + ")");
  return times;
}

/// A morph-weights channel: the node's mesh's target count of scalars per key (3 times that for
/// cubic spline), stored on the node.
void loadWeightChannel(const Context& ctx, Scene& scene, const tinygltf::AnimationChannel& ch,
                       const tinygltf::AnimationSampler& s, const std::string& who) {
  const tinygltf::Node& gnode = ctx.model.nodes[size_t(ch.target_node)];
  if (gnode.mesh < 0 || size_t(gnode.mesh) >= ctx.model.meshes.size() ||
      ctx.model.meshes[size_t(gnode.mesh)].primitives.empty())
    ctx.fail(who + ": animates the weights of " + ctx.nodeLabel(ch.target_node) + ", which has no mesh");
  Node& node = scene.nodes[size_t(ch.target_node)];
  if (!node.weightAnimation.times.empty())
    ctx.fail(who + ": a second weights channel for " + ctx.nodeLabel(ch.target_node));
  WeightChannel out;
  out.interpolation = interpolationOf(ctx, s, who);
  out.count = ctx.model.meshes[size_t(gnode.mesh)].primitives[0].targets.size();
  out.times = readTimes(ctx, s.input, who);
  const AccessorValues values = readFloatAccessor(ctx, s.output, kWeightsOutput);
  const size_t perKey = out.interpolation == Interpolation::kCubicSpline ? 3 : 1;
  if (out.count == 0 || values.count != out.times.size() * perKey * out.count)
    ctx.fail("accessor " + std::to_string(s.output) + ": " + std::to_string(values.count) + " weights for " +
             std::to_string(out.times.size()) + " keys of " + std::to_string(out.count) + " morph targets in " + who);
  out.values = values.values;
  node.weightAnimation = std::move(out);
}

}  // namespace

void loadAnimation(Context& ctx, Scene& scene, int which) {
  const tinygltf::Model& model = ctx.model;
  if (model.animations.empty()) return;
  if (which < 0 || size_t(which) >= model.animations.size())
    ctx.fail("animation " + std::to_string(which) + " does not exist (" + std::to_string(model.animations.size()) +
             " animations)");
  if (model.animations.size() > 1)
    ctx.warnings.add("animations", "the file has " + std::to_string(model.animations.size()) +
                                       " animations; only animation " + std::to_string(which) + " is played");

  const tinygltf::Animation& anim = model.animations[size_t(which)];
  const std::string who = "animation " + std::to_string(which);
  for (size_t ci = 0; ci < anim.channels.size(); ++ci) {
    const tinygltf::AnimationChannel& ch = anim.channels[ci];
    const std::string cwho = who + " channel " + std::to_string(ci);
    if (ch.target_node < 0) continue;  // spec: a channel without a node is ignored
    if (size_t(ch.target_node) >= scene.nodes.size())
      ctx.fail(cwho + ": node " + std::to_string(ch.target_node) + " does not exist");
    if (ch.sampler < 0 || size_t(ch.sampler) >= anim.samplers.size())
      ctx.fail(cwho + ": sampler " + std::to_string(ch.sampler) + " does not exist");
    const tinygltf::AnimationSampler& s = anim.samplers[size_t(ch.sampler)];

    AnimationChannel out;
    if (ch.target_path == "translation") out.path = AnimationChannel::Path::kTranslation;
    else if (ch.target_path == "rotation") out.path = AnimationChannel::Path::kRotation;
    else if (ch.target_path == "scale") out.path = AnimationChannel::Path::kScale;
    else if (ch.target_path == "weights") {
      loadWeightChannel(ctx, scene, ch, s, cwho);
      continue;
    } else {
      ctx.fail(cwho + ": unknown target path '" + ch.target_path + "'");
    }
    if (s.interpolation == "LINEAR") out.interpolation = Interpolation::kLinear;
    else if (s.interpolation == "STEP") out.interpolation = Interpolation::kStep;
    else if (s.interpolation == "CUBICSPLINE") out.interpolation = Interpolation::kCubicSpline;
    else ctx.fail(who + " sampler " + std::to_string(ch.sampler) + ": unknown interpolation '" + s.interpolation + "'");

    Node& node = scene.nodes[size_t(ch.target_node)];
    if (node.hasMatrix)
      ctx.fail(cwho + ": targets " + ctx.nodeLabel(ch.target_node) + ", which has a matrix (not animatable)");
    for (const AnimationChannel& existing : node.animation)
      if (existing.path == out.path)
        ctx.fail(cwho + ": a second " + ch.target_path + " channel for " + ctx.nodeLabel(ch.target_node));

    const AccessorValues times = readFloatAccessor(ctx, s.input, kTimes);
    out.times = times.values;
    for (size_t k = 1; k < out.times.size(); ++k)
      if (!(out.times[k] > out.times[k - 1]))
        ctx.fail("accessor " + std::to_string(s.input) + ": keyframe times are not strictly increasing at key " +
                 std::to_string(k) + " (" + cwho + ")");
    const bool rotation = out.path == AnimationChannel::Path::kRotation;
    const AccessorValues values = readFloatAccessor(ctx, s.output, rotation ? kRotationOutput : kVec3Output);
    const size_t perKey = out.interpolation == Interpolation::kCubicSpline ? 3 : 1;
    if (values.count != times.count * perKey)
      ctx.fail("accessor " + std::to_string(s.output) + ": " + std::to_string(values.count) +
               " output values for " + std::to_string(times.count) + " keys (" +
               (perKey == 3 ? "CUBICSPLINE needs 3 per key" : "1 per key") + ") in " + cwho);
    const size_t c = size_t(values.components);
    out.values.resize(values.count);
    for (size_t i = 0; i < values.count; ++i) {
      const float* v = &values.values[i * c];
      out.values[i] = glm::vec4(v[0], v[1], v[2], c == 4 ? v[3] : 0.0f);
    }
    node.animation.push_back(std::move(out));
  }
}

}  // namespace deepref::renderer::gltf
