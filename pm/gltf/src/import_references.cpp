// The indices the container writer copies into its output unread (a skin's skeleton, a node's
// camera and light, a texture's image and sampler, a material's textures, an image's bufferView):
// each must name an object that exists, or the output would name one that does not.
#include <cstdint>
#include <utility>

#include "import_internal.h"

namespace pm::importer {
namespace {

void check(int index, std::size_t count, const std::string& what, const char* kind) {
  if (index < -1 || (index >= 0 && std::size_t(index) >= count))
    fail(what + ": " + kind + " " + std::to_string(index) + " does not exist");
}

void check_node(const tinygltf::Model& m, std::size_t i) {
  const std::string label = "node " + std::to_string(i);
  check(m.nodes[i].camera, m.cameras.size(), label, "camera");
  const auto ext = m.nodes[i].extensions.find("KHR_lights_punctual");
  if (ext != m.nodes[i].extensions.end() && ext->second.Has("light")) {
    const tinygltf::Value& light = ext->second.Get("light");
    if (!light.IsInt()) fail(label + ": KHR_lights_punctual light is not an index");
    check(light.GetNumberAsInt(), m.lights.size(), label + " KHR_lights_punctual", "light");
  }
  const auto instancing = m.nodes[i].extensions.find("EXT_mesh_gpu_instancing");
  if (instancing != m.nodes[i].extensions.end() && instancing->second.Has("attributes")) {
    const tinygltf::Value& attributes = instancing->second.Get("attributes");
    if (!attributes.IsObject()) fail(label + ": EXT_mesh_gpu_instancing attributes is not an object");
    for (const std::string& name : attributes.Keys()) {
      const tinygltf::Value& a = attributes.Get(name);
      if (!a.IsInt()) fail(label + " EXT_mesh_gpu_instancing " + name + ": accessor is not an index");
      check(a.GetNumberAsInt(), m.accessors.size(), label + " EXT_mesh_gpu_instancing " + name, "accessor");
    }
  }
}

// Element size of an accessor as stored (matrix column padding left out: a lower bound).
uint64_t element_bytes(const tinygltf::Accessor& a) {
  const int components = tinygltf::GetNumComponentsInType(uint32_t(a.type));
  const int size = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
  return components > 0 && size > 0 ? uint64_t(components) * uint64_t(size) : 0;
}

void check_material(const tinygltf::Model& m, std::size_t i) {
  const tinygltf::Material& mat = m.materials[i];
  const std::string label = "material " + std::to_string(i);
  for (const auto& [slot, index] : {std::pair{"baseColorTexture", mat.pbrMetallicRoughness.baseColorTexture.index},
                                    {"metallicRoughnessTexture", mat.pbrMetallicRoughness.metallicRoughnessTexture.index},
                                    {"normalTexture", mat.normalTexture.index},
                                    {"occlusionTexture", mat.occlusionTexture.index},
                                    {"emissiveTexture", mat.emissiveTexture.index}})
    check(index, m.textures.size(), label + " " + slot, "texture");
}

}  // namespace

void check_unread_accessors(const tinygltf::Model& m) {
  for (std::size_t i = 0; i < m.accessors.size(); ++i) {
    const tinygltf::Accessor& a = m.accessors[i];
    const std::string label = "accessor " + std::to_string(i);
    if (a.bufferView < 0 || a.count == 0) continue;
    if (std::size_t(a.bufferView) >= m.bufferViews.size())
      fail(label + ": bufferView " + std::to_string(a.bufferView) + " does not exist");
    const tinygltf::BufferView& view = m.bufferViews[std::size_t(a.bufferView)];
    const uint64_t elem = element_bytes(a);
    if (elem == 0) fail(label + ": unknown type or component type");
    const uint64_t stride = view.byteStride ? uint64_t(view.byteStride) : elem;
    const uint64_t length = view.byteLength;
    // byteOffset + (count - 1) * stride + elem <= byteLength, without overflow.
    const bool fits = a.byteOffset <= length && elem <= length - a.byteOffset &&
                      uint64_t(a.count - 1) <= (length - a.byteOffset - elem) / stride;
    if (!fits)
      fail(label + ": byteOffset " + std::to_string(a.byteOffset) + " + " + std::to_string(a.count) +
           " elements of stride " + std::to_string(stride) + " run past bufferView " + std::to_string(a.bufferView) +
           " (" + std::to_string(view.byteLength) + " bytes)");
  }
}

void check_references(const tinygltf::Model& m) {
  if (m.defaultScene >= 0 && std::size_t(m.defaultScene) >= m.scenes.size())
    fail("scene " + std::to_string(m.defaultScene) + " does not exist (the document has " +
         std::to_string(m.scenes.size()) + " scenes)");
  for (size_t i = 0; i < m.skins.size(); ++i)
    check(m.skins[i].skeleton, m.nodes.size(), "skin " + std::to_string(i) + " skeleton", "node");
  for (size_t i = 0; i < m.nodes.size(); ++i) check_node(m, i);
  for (size_t i = 0; i < m.textures.size(); ++i) {
    check(m.textures[i].source, m.images.size(), "texture " + std::to_string(i), "image");
    check(m.textures[i].sampler, m.samplers.size(), "texture " + std::to_string(i), "sampler");
  }
  for (size_t i = 0; i < m.materials.size(); ++i) check_material(m, i);
  for (size_t i = 0; i < m.images.size(); ++i)
    if (m.images[i].bufferView < -1 || m.images[i].bufferView >= int(m.bufferViews.size()))
      check(m.images[i].bufferView, m.bufferViews.size(), "image " + std::to_string(i), "bufferView");
}

}  // namespace pm::importer
