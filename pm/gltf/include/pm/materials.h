// The glTF metallic-roughness materials of a scene, as a renderer needs them: factors, texture
// references (with KHR_texture_transform folded in) and each image's encoded bytes. Pixels are not
// decoded here (the importer never needs them); the viewer decodes PNG and JPEG itself.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "pm/scene.h"

namespace pm {

struct TextureRef {
  int image = -1;  // index into SceneMaterials::images, -1 = none
  int texcoord = 0;
  // KHR_texture_transform as the 3x3 matrix uv' = T * R * S * uv (identity when absent).
  glm::mat3 transform{1.0f};
  // glTF sampler enums (0 = unset: the renderer's default, linear + repeat).
  int mag_filter = 0, min_filter = 0, wrap_s = 10497, wrap_t = 10497;
  bool present() const { return image >= 0; }
};

enum class AlphaMode { kOpaque, kMask, kBlend };

struct Material {
  std::string name;
  glm::vec4 base_color{1.0f};
  TextureRef base_color_texture;
  float metallic = 1.0f, roughness = 1.0f;
  TextureRef metallic_roughness_texture;  // B metallic, G roughness
  TextureRef normal_texture;
  float normal_scale = 1.0f;
  TextureRef occlusion_texture;  // R
  float occlusion_strength = 1.0f;
  TextureRef emissive_texture;
  glm::vec3 emissive{0.0f};
  AlphaMode alpha_mode = AlphaMode::kOpaque;
  float alpha_cutoff = 0.5f;
  bool double_sided = false;
};

struct EncodedImage {
  std::string name;       // the image's name or uri, for messages
  std::string mime_type;  // as the file says (may be empty for an external uri)
  std::vector<uint8_t> bytes;  // encoded PNG/JPEG/...; empty when the file held none that loaded
};

struct SceneMaterials {
  std::vector<Material> materials;  // glTF material order (Primitive::material indexes this)
  std::vector<EncodedImage> images;
};

// The materials of a scene from load_scene()/load_container(); empty when it has no source
// document. Out-of-range texture or image references become "no texture".
SceneMaterials scene_materials(const Scene& scene);

}  // namespace pm
