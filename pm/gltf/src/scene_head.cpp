// load_scene_head: the Scene of a streamable container (format 3.x) from its JSON and the head of
// its BIN chunk, before the stream, the PM primitives' full-detail accessors and the images
// arrived. A GLB is framed again in memory from the JSON (buffer 0's byteLength set to the head's
// size) and the head's bytes, and goes through load_scene's path with the PM primitives (the
// extension's domains[*].primitives[*]) taken as metadata only: every other object is read and
// range-checked as load_scene does, so a view of the head that points past it is an error.
#include <cstdint>
#include <algorithm>
#include <cstring>
#include <limits>
#include <new>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "import_internal.h"
#include "pm/container.h"
#include "pm/gltf_import.h"

namespace pm {
namespace {

using importer::fail;

void put_u32(std::vector<unsigned char>& out, uint32_t v) {
  unsigned char b[4];
  std::memcpy(b, &v, 4);
  out.insert(out.end(), b, b + 4);
}

// An index field of the extension: a non-negative integer, or a failure naming it.
int index_field(const nlohmann::json& object, const char* key, const std::string& label) {
  const auto it = object.find(key);
  if (it == object.end()) fail(label + ": '" + key + "' is missing");
  if (!it->is_number_integer() || it->get<int64_t>() < 0 || it->get<int64_t>() > std::numeric_limits<int>::max())
    fail(label + ": '" + key + "' is not a non-negative integer");
  return int(it->get<int64_t>());
}

// The (mesh, primitive) pairs the extension's domains list, each checked to exist.
std::set<std::pair<int, int>> pm_primitives(const nlohmann::json& doc) {
  std::set<std::pair<int, int>> out;
  const auto exts = doc.find("extensions");
  if (exts == doc.end() || !exts->is_object()) return out;
  const auto ext = exts->find(kExtensionName);
  if (ext == exts->end()) return out;
  const std::string base = std::string("extensions.") + kExtensionName;
  if (!ext->is_object()) fail(base + " is not an object");
  const auto domains = ext->find("domains");
  if (domains == ext->end()) return out;
  if (!domains->is_array()) fail(base + ".domains is not an array");
  const auto meshes = doc.find("meshes");
  for (std::size_t d = 0; d < domains->size(); ++d) {
    const nlohmann::json& domain = (*domains)[d];
    const std::string dl = base + ".domains[" + std::to_string(d) + "]";
    if (!domain.is_object()) fail(dl + " is not an object");
    const auto prims = domain.find("primitives");
    if (prims == domain.end() || !prims->is_array()) fail(dl + ".primitives is missing or not an array");
    for (std::size_t k = 0; k < prims->size(); ++k) {
      const std::string pl = dl + ".primitives[" + std::to_string(k) + "]";
      if (!(*prims)[k].is_object()) fail(pl + " is not an object");
      const int mesh = index_field((*prims)[k], "mesh", pl), prim = index_field((*prims)[k], "primitive", pl);
      if (meshes == doc.end() || !meshes->is_array() || std::size_t(mesh) >= meshes->size())
        fail(pl + ": mesh " + std::to_string(mesh) + " does not exist");
      const nlohmann::json& m = (*meshes)[std::size_t(mesh)];
      const auto mp = m.is_object() ? m.find("primitives") : m.end();
      if (!m.is_object() || mp == m.end() || !mp->is_array() || std::size_t(prim) >= mp->size())
        fail(pl + ": mesh " + std::to_string(mesh) + " has no primitive " + std::to_string(prim));
      out.insert({mesh, prim});
    }
  }
  return out;
}

// The bufferViews accessor `a` reads (its own and a sparse accessor's two).
void accessor_views(const nlohmann::json& accessors, const nlohmann::json& index, std::set<int64_t>* out) {
  if (!index.is_number_integer() || !accessors.is_array() || index.get<int64_t>() < 0 ||
      uint64_t(index.get<int64_t>()) >= accessors.size())
    return;
  const nlohmann::json& a = accessors[std::size_t(index.get<int64_t>())];
  if (!a.is_object()) return;
  if (a.contains("bufferView") && a["bufferView"].is_number_integer()) out->insert(a["bufferView"].get<int64_t>());
  const auto sparse = a.find("sparse");
  if (sparse != a.end() && sparse->is_object())
    for (const char* part : {"indices", "values"})
      if (sparse->contains(part) && (*sparse)[part].is_object() && (*sparse)[part].contains("bufferView") &&
          (*sparse)[part]["bufferView"].is_number_integer())
        out->insert((*sparse)[part]["bufferView"].get<int64_t>());
}

}  // namespace

Expected<uint64_t> scene_head_size(std::string_view json) {
  try {
    const nlohmann::json doc = nlohmann::json::parse(json.begin(), json.end(), nullptr, false);
    if (doc.is_discarded() || !doc.is_object()) fail("the JSON chunk is not a JSON object");
    const std::set<std::pair<int, int>> pm = pm_primitives(doc);
    const nlohmann::json none = nlohmann::json::array();
    const nlohmann::json& accessors = doc.contains("accessors") ? doc["accessors"] : none;
    // What the importer reads: the skins' inverse bind matrices, the clips' keys, the other
    // primitives' accessors (and their Draco streams), and every meshopt view it decodes (all but
    // the PM primitives'). An accessor nothing names is only checked against its view's length.
    std::set<int64_t> needed, pm_views;
    const nlohmann::json& meshes = doc.contains("meshes") ? doc["meshes"] : none;
    auto primitive_accessors = [&](const nlohmann::json& p, std::set<int64_t>* views) {
      if (p.contains("attributes") && p["attributes"].is_object())
        for (const auto& [name, a] : p["attributes"].items()) accessor_views(accessors, a, views);
      if (p.contains("indices")) accessor_views(accessors, p["indices"], views);
      if (p.contains("targets") && p["targets"].is_array())
        for (const nlohmann::json& t : p["targets"])
          if (t.is_object())
            for (const auto& [name, a] : t.items()) accessor_views(accessors, a, views);
    };
    for (std::size_t mi = 0; meshes.is_array() && mi < meshes.size(); ++mi) {
      const nlohmann::json& m = meshes[mi];
      if (!m.is_object() || !m.contains("primitives") || !m["primitives"].is_array()) continue;
      for (std::size_t pi = 0; pi < m["primitives"].size(); ++pi) {
        const nlohmann::json& p = m["primitives"][pi];
        if (!p.is_object()) continue;
        const bool is_pm = pm.count({int(mi), int(pi)}) > 0;
        primitive_accessors(p, is_pm ? &pm_views : &needed);
        if (!is_pm && p.contains("extensions") && p["extensions"].is_object() &&
            p["extensions"].contains("KHR_draco_mesh_compression") && p["extensions"]["KHR_draco_mesh_compression"].is_object()) {
          const nlohmann::json& d = p["extensions"]["KHR_draco_mesh_compression"];
          if (d.contains("bufferView") && d["bufferView"].is_number_integer()) needed.insert(d["bufferView"].get<int64_t>());
        }
      }
    }
    if (doc.contains("skins") && doc["skins"].is_array())
      for (const nlohmann::json& skin : doc["skins"])
        if (skin.is_object() && skin.contains("inverseBindMatrices")) accessor_views(accessors, skin["inverseBindMatrices"], &needed);
    if (doc.contains("animations") && doc["animations"].is_array())
      for (const nlohmann::json& anim : doc["animations"])
        if (anim.is_object() && anim.contains("samplers") && anim["samplers"].is_array())
          for (const nlohmann::json& sampler : anim["samplers"])
            if (sampler.is_object())
              for (const char* key : {"input", "output"})
                if (sampler.contains(key)) accessor_views(accessors, sampler[key], &needed);
    // The end of the last needed view of buffer 0 (a meshopt view: of its compressed bytes too).
    uint64_t end = 0;
    const nlohmann::json& views = doc.contains("bufferViews") ? doc["bufferViews"] : none;
    auto field = [](const nlohmann::json& o, const char* key) -> uint64_t {
      return o.contains(key) && o[key].is_number_unsigned() ? o[key].get<uint64_t>() : 0;
    };
    auto reach = [&](const nlohmann::json& o) {
      const uint64_t offset = field(o, "byteOffset"), length = field(o, "byteLength");
      if (!o.contains("buffer") || !o["buffer"].is_number_integer() || o["buffer"].get<int64_t>() != 0) return;
      if (offset > UINT64_MAX - length) fail("a bufferView's byteOffset + byteLength overflows");
      end = std::max(end, offset + length);
    };
    for (std::size_t v = 0; views.is_array() && v < views.size(); ++v) {
      if (!views[v].is_object()) continue;
      const bool meshopt = views[v].contains("extensions") && views[v]["extensions"].is_object() &&
                           views[v]["extensions"].contains("EXT_meshopt_compression") &&
                           views[v]["extensions"]["EXT_meshopt_compression"].is_object();
      if (meshopt && !pm_views.count(int64_t(v))) reach(views[v]["extensions"]["EXT_meshopt_compression"]);  // decoded
      if (needed.count(int64_t(v))) reach(views[v]);
    }
    return end;
  } catch (const std::bad_alloc&) {
    return Error{"out of memory"};
  } catch (const std::exception& e) {
    return Error{e.what()};
  }
}

Expected<Scene> load_scene_head(std::string_view json, const void* head, std::size_t head_size, const std::string& name,
                                const LoadOptions& options) {
  std::vector<unsigned char> glb;
  std::set<std::pair<int, int>> metadata_only;
  try {
    if (json.size() > options.memory_budget || head_size > options.memory_budget - json.size())
      fail("the JSON and the head (" + std::to_string(json.size() + head_size) + " bytes) are over the memory budget");
    nlohmann::json doc = nlohmann::json::parse(json.begin(), json.end(), nullptr, false);
    if (doc.is_discarded() || !doc.is_object()) fail("the JSON chunk is not a JSON object");
    // The BIN chunk is buffer 0 (no uri); only its head is here.
    const auto buffers = doc.find("buffers");
    if (buffers == doc.end() || !buffers->is_array() || buffers->empty() || !(*buffers)[0].is_object())
      fail("buffer 0 (the GLB's BIN chunk) is missing");
    nlohmann::json& bin = (*buffers)[0];
    if (bin.contains("uri")) fail("buffer 0 has a uri: it is not the GLB's BIN chunk");
    const auto length = bin.find("byteLength");
    if (length == bin.end() || !length->is_number_unsigned())
      fail("buffer 0: byteLength is missing or not a non-negative integer");
    if (uint64_t(head_size) > length->get<uint64_t>())
      fail("the head (" + std::to_string(head_size) + " bytes) is longer than buffer 0 (" +
           std::to_string(length->get<uint64_t>()) + " bytes)");
    if (head_size > std::numeric_limits<uint32_t>::max() - 64 - json.size())
      fail("files of 4 GiB or more are not supported");
    *length = uint64_t(head_size);
    metadata_only = pm_primitives(doc);
    std::string text = doc.dump();
    while (text.size() % 4) text.push_back(' ');
    const std::size_t bin_padded = (head_size + 3) & ~std::size_t(3);
    const uint64_t total = 12 + 8 + uint64_t(text.size()) + (head_size ? 8 + uint64_t(bin_padded) : 0);
    if (total > std::numeric_limits<uint32_t>::max()) fail("files of 4 GiB or more are not supported");
    glb.reserve(std::size_t(total));
    glb.insert(glb.end(), {'g', 'l', 'T', 'F'});
    put_u32(glb, 2);
    put_u32(glb, uint32_t(total));
    put_u32(glb, uint32_t(text.size()));
    put_u32(glb, 0x4E4F534Au);  // JSON
    glb.insert(glb.end(), text.begin(), text.end());
    if (head_size) {
      put_u32(glb, uint32_t(bin_padded));
      put_u32(glb, 0x004E4942u);  // BIN
      const auto* bytes = static_cast<const unsigned char*>(head);
      glb.insert(glb.end(), bytes, bytes + head_size);
      glb.resize(std::size_t(total), 0);
    }
  } catch (const std::bad_alloc&) {
    return Error{name + ": out of memory"};
  } catch (const std::exception& e) {
    return Error{name + ": " + e.what()};
  }
  LoadOptions rest = options;
  rest.memory_budget = options.memory_budget - std::min(options.memory_budget, json.size());
  return importer::load_document(glb.data(), glb.size(), name, "", rest, &metadata_only);
}

}  // namespace pm
