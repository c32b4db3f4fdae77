// What of the source document stays. The rewritten primitives are cleared (their accessors,
// their morph targets' too: the PM carries them; the primitive keeps its target count), as are
// animations without channels; an accessor only the cleared primitives used stays in its slot
// as a stand-in without data (count 1, zeros); and the extensions nothing uses any more go.
// Mesh and node weights and weight animations stay as they are.
#include <algorithm>

#include "write_internal.h"

namespace pm::writer {

void erase_extension(tinygltf::Model& m, const std::string& name) {
  m.extensions.erase(name);
  for (auto* list : {&m.extensionsUsed, &m.extensionsRequired})
    list->erase(std::remove(list->begin(), list->end(), name), list->end());
}

void use_extension(tinygltf::Model& m, const std::string& name) {
  if (std::find(m.extensionsUsed.begin(), m.extensionsUsed.end(), name) == m.extensionsUsed.end())
    m.extensionsUsed.push_back(name);
}

namespace {

// Clears `prim`, marking the accessors it used in `replaced`.
void clear_primitive(tinygltf::Primitive& prim, std::vector<bool>& replaced) {
  auto mark = [&](int a) {
    if (a >= 0 && std::size_t(a) < replaced.size()) replaced[a] = true;
  };
  for (auto& target : prim.targets) {
    for (auto& [name, a] : target) mark(a);
    target.clear();
  }
  for (auto& [name, a] : prim.attributes) mark(a);
  mark(prim.indices);
  prim.attributes.clear();
  prim.indices = -1;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  // The new indices are neither Draco-compressed nor fans of the source's n-gons.
  prim.extensions.erase("KHR_draco_mesh_compression");
  prim.extensions.erase("FB_ngon_encoding");
}

// An animation without channels goes (glTF needs one; tinygltf would write it as null), and the
// pose records' clip indices follow; returns the removed ones' indices.
std::vector<int> remove_empty_animations(tinygltf::Model& m) {
  std::vector<int> removed;
  std::vector<tinygltf::Animation> kept;
  for (std::size_t a = 0; a < m.animations.size(); ++a) {
    if (m.animations[a].channels.empty()) {
      removed.push_back(int(a));
      continue;
    }
    kept.push_back(std::move(m.animations[a]));
  }
  m.animations = std::move(kept);
  return removed;
}

// Which accessors the document still uses.
std::vector<bool> referenced_accessors(const tinygltf::Model& m) {
  const std::size_t n = m.accessors.size();
  std::vector<bool> referenced(n, false);
  auto ref = [&](int a) {
    if (a >= 0 && std::size_t(a) < n) referenced[a] = true;
  };
  for (auto& mesh : m.meshes)
    for (auto& prim : mesh.primitives) {
      for (auto& [name, a] : prim.attributes) ref(a);
      ref(prim.indices);
      for (auto& target : prim.targets)
        for (auto& [name, a] : target) ref(a);
    }
  for (auto& skin : m.skins) ref(skin.inverseBindMatrices);
  for (auto& anim : m.animations)
    for (auto& s : anim.samplers) {
      ref(s.input);
      ref(s.output);
    }
  return referenced;
}

// Whether an attribute `name` (empty: a morph target's) stored as accessor `index` is in a form
// core glTF allows, without KHR_mesh_quantization.
bool core_form(const tinygltf::Model& m, const std::string& name, int index) {
  if (index < 0 || std::size_t(index) >= m.accessors.size()) return true;
  const tinygltf::Accessor& a = m.accessors[index];
  const bool fl = a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT;
  const bool unorm8_16 = a.normalized && (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                                          a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
  if (name.rfind("TEXCOORD_", 0) == 0 || name.rfind("COLOR_", 0) == 0 || name.rfind("WEIGHTS_", 0) == 0)
    return fl || unorm8_16;
  if (name.rfind("JOINTS_", 0) == 0 || name.rfind("_", 0) == 0) return true;
  return fl;  // POSITION, NORMAL, TANGENT and every morph target attribute
}

}  // namespace

Stripped strip_rewritten(tinygltf::Model& m, const WritePlan& plan) {
  Stripped out;
  out.replaced.assign(m.accessors.size(), false);
  for (int mi : plan.touched_meshes) {
    tinygltf::Mesh& mesh = m.meshes[mi];
    for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi)
      if (plan.out.count({mi, int(pi)})) clear_primitive(mesh.primitives[pi], out.replaced);
  }
  out.removed_animations = remove_empty_animations(m);
  return out;
}

void retire_replaced_accessors(tinygltf::Model& m, const std::vector<bool>& replaced) {
  const std::vector<bool> referenced = referenced_accessors(m);
  for (std::size_t a = 0; a < m.accessors.size(); ++a) {
    if (referenced[a] || !replaced[a]) continue;
    tinygltf::Accessor& acc = m.accessors[a];
    acc.bufferView = -1;
    acc.byteOffset = 0;
    acc.count = 1;
    acc.sparse = {};
    acc.minValues.clear();
    acc.maxValues.clear();
  }
}

void drop_unused_primitive_extensions(tinygltf::Model& m) {
  for (const char* name : {"KHR_draco_mesh_compression", "FB_ngon_encoding"}) {
    bool used = false;
    for (const auto& mesh : m.meshes)
      for (const auto& prim : mesh.primitives) used = used || prim.extensions.count(name);
    if (!used) erase_extension(m, name);
  }
}

// KHR_mesh_quantization stays only while some attribute (of a primitive not rewritten) is still
// stored in a form core glTF does not allow.
void drop_unused_quantization(tinygltf::Model& m) {
  for (const auto& mesh : m.meshes)
    for (const auto& prim : mesh.primitives) {
      for (const auto& [name, a] : prim.attributes)
        if (!core_form(m, name, a)) return;
      for (const auto& target : prim.targets)
        for (const auto& [name, a] : target)
          if (!core_form(m, "", a)) return;
    }
  erase_extension(m, "KHR_mesh_quantization");
}

}  // namespace pm::writer
