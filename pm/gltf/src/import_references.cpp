// The indices the container writer copies into its output unread (a skin's skeleton, a node's
// camera and light, a texture's image and sampler, a material's textures, an image's bufferView):
// each must name an object that exists, or the output would name one that does not.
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

void check_references(const tinygltf::Model& m) {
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
