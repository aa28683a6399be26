#include "renderer/volume/vdb_plugin.h"

#include <dlfcn.h>
#include <link.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "common/error.h"

// Set by renderer/CMakeLists.txt (and python/CMakeLists.txt for the installed Python module).
#ifndef DEEPREF_VDB_PLUGIN_FILE
#error "DEEPREF_VDB_PLUGIN_FILE must be defined by the build (renderer/CMakeLists.txt)"
#endif

namespace deepref::renderer::volume::detail {

namespace {

namespace fs = std::filesystem;

/// The folder of the executable or shared object this code is linked into.
fs::path binaryFolder() {
  Dl_info info{};
  link_map* map = nullptr;
  std::error_code ec;
  if (dladdr1(reinterpret_cast<void*>(&vdbPlugin), &info, reinterpret_cast<void**>(&map), RTLD_DL_LINKMAP) && map &&
      map->l_name && map->l_name[0])
    return fs::weakly_canonical(map->l_name, ec).parent_path();
  return fs::read_symlink("/proc/self/exe", ec).parent_path();  // the main program's link map has no name
}

std::vector<fs::path> candidates() {
  if (const char* chosen = std::getenv("DEEPREF_OPENVDB_PLUGIN"); chosen && *chosen) return {fs::path(chosen)};
  std::vector<fs::path> out;
  const fs::path here = binaryFolder();
  std::stringstream relative(DEEPREF_VDB_PLUGIN_RELATIVE);  // ':'-separated, from the binary's folder
  for (std::string rel; std::getline(relative, rel, ':');)
    if (!rel.empty() && !here.empty()) out.push_back((here / rel / DEEPREF_VDB_PLUGIN_FILE).lexically_normal());
  out.emplace_back(DEEPREF_VDB_PLUGIN_BUILD_PATH);
  out.emplace_back(DEEPREF_VDB_PLUGIN_INSTALL_PATH);
  return out;
}

struct Loaded {
  const VdbPlugin* plugin = nullptr;
  std::string error;
};

/// One candidate: the plugin, or why not (appended to `why`).
const VdbPlugin* tryLoad(const fs::path& path, std::string& why) {
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);  // kept open for the life of the process
  if (!handle) {
    const char* e = dlerror();
    why += "; cannot load " + quotedName(path.string()) + " (" + escapeText(e ? e : "no reason given") + ")";
    return nullptr;
  }
  auto entry = reinterpret_cast<VdbPluginEntryFunction>(dlsym(handle, kVdbPluginEntry));
  const VdbPlugin* plugin = entry ? entry() : nullptr;
  if (plugin && plugin->abi == kVdbPluginAbi && std::strcmp(plugin->version, DEEPREF_VERSION) == 0 && plugin->load &&
      plugin->write)
    return plugin;
  why += "; " + quotedName(path.string()) + " is not the plugin of this build (deepref " DEEPREF_VERSION ")";
  return nullptr;
}

Loaded loadPlugin() {
  Loaded out;
  std::string why, looked;
  for (const fs::path& path : candidates()) {
    looked += (looked.empty() ? "" : ", ") + quotedName(path.string());
    std::error_code ec;
    if (fs::is_regular_file(path, ec) && (out.plugin = tryLoad(path, why))) return out;
  }
  out.error = "OpenVDB support is not available: no usable plugin among " + looked + why;
  return out;
}

}  // namespace

const VdbPlugin& vdbPlugin(const std::string& what) {
  static const Loaded loaded = loadPlugin();
  if (!loaded.plugin) throw Error(what + ": " + loaded.error);
  return *loaded.plugin;
}

}  // namespace deepref::renderer::volume::detail
