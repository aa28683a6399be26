// Stable object ids (docs/deep-format.md, "Object ids"): every object of a scene
// gets the MurmurHash3_x86_32 (seed 0) of its name, so the same object has the
// same id in every render and separately rendered files merge without clashes.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "renderer/scene/scene.h"

namespace deepref::renderer {

using NameHash = std::function<uint32_t(const std::string&)>;

/// Replaces the loader's object numbers (Instance::objectId, Volume::objectId;
/// the instances of one node share one) by the hash of each object's name
/// (objectName, or `name` where that is empty), and sets objectName to the name
/// the manifest will give. Objects are taken in order (instances by their loader
/// number, then volumes). An object whose name hashes to 0 (kept for "no
/// object"), to an earlier object's id, or is an earlier object's name, is named
/// NAME#1 (else NAME#2, ...: the first whose hash is neither 0 nor taken), with a
/// warning in scene.warnings naming both objects and the id. `hash` defaults to
/// deep::exr::objectIdHash; tests pass another to force collisions.
void assignObjectIds(Scene& scene, const NameHash& hash = {});

}  // namespace deepref::renderer
