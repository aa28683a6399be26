#include "renderer/object_ids.h"

#include <map>
#include <set>
#include <vector>

#include "deep/exr/deep_exr.h"

namespace deepref::renderer {

namespace {

struct Object {
  std::string name;
  std::vector<uint32_t*> ids;           // the objectId fields of its instances (or volume)
  std::vector<std::string*> names;      // their objectName fields
};

std::vector<Object> objectsOf(Scene& scene) {
  std::map<uint32_t, Object> byNumber;  // the loader's numbers, ascending
  for (Instance& inst : scene.instances) {
    if (inst.objectId == 0) continue;
    Object& o = byNumber[inst.objectId];
    if (o.ids.empty()) o.name = inst.objectName.empty() ? inst.name : inst.objectName;
    o.ids.push_back(&inst.objectId);
    o.names.push_back(&inst.objectName);
  }
  std::vector<Object> objects;
  for (auto& entry : byNumber) objects.push_back(std::move(entry.second));
  for (Volume& v : scene.volumes) {
    if (v.objectId == 0) continue;
    objects.push_back(Object{v.objectName.empty() ? v.name : v.objectName, {&v.objectId}, {&v.objectName}});
  }
  return objects;
}

}  // namespace

void assignObjectIds(Scene& scene, const NameHash& hashArg) {
  const NameHash hash = hashArg ? hashArg : NameHash(&deep::exr::objectIdHash);
  std::map<uint32_t, std::string> owner;  // id -> name
  std::set<std::string> taken;
  for (Object& o : objectsOf(scene)) {
    std::string name = o.name, why;
    uint32_t id = hash(name);
    for (int k = 1; id == 0 || owner.count(id) || taken.count(name); ++k) {
      if (why.empty())
        why = taken.count(name) ? "is also the name of another object"
              : id == 0         ? "hashes to 0, which means \"no object\""
                                : "hashes to " + std::to_string(id) + ", the id of '" + owner[id] + "'";
      name = o.name + "#" + std::to_string(k);
      id = hash(name);
    }
    if (!why.empty())
      scene.warnings.push_back("object '" + o.name + "': its name " + why + "; written as '" + name + "' (objectid " +
                               std::to_string(id) + ")");
    owner[id] = name;
    taken.insert(name);
    for (uint32_t* field : o.ids) *field = id;
    for (std::string* field : o.names) *field = name;
  }
}

}  // namespace deepref::renderer
