#include "pm/materials.h"

#include <cmath>

#include "source_document.h"

namespace pm {
namespace {

double number(const tinygltf::Value& v, double fallback) { return v.IsNumber() ? v.GetNumberAsDouble() : fallback; }

// KHR_texture_transform: offset, rotation (radians, counter-clockwise in uv), scale, texCoord.
glm::mat3 texture_transform(const tinygltf::ExtensionMap& ext, int* texcoord) {
  auto it = ext.find("KHR_texture_transform");
  if (it == ext.end() || !it->second.IsObject()) return glm::mat3(1.0f);
  const tinygltf::Value& t = it->second;
  glm::vec2 offset(0.0f), scale(1.0f);
  if (t.Has("offset") && t.Get("offset").ArrayLen() == 2)
    offset = glm::vec2(float(number(t.Get("offset").Get(0), 0)), float(number(t.Get("offset").Get(1), 0)));
  if (t.Has("scale") && t.Get("scale").ArrayLen() == 2)
    scale = glm::vec2(float(number(t.Get("scale").Get(0), 1)), float(number(t.Get("scale").Get(1), 1)));
  float r = t.Has("rotation") ? float(number(t.Get("rotation"), 0)) : 0.0f;
  if (t.Has("texCoord")) *texcoord = int(number(t.Get("texCoord"), *texcoord));
  // Column-major, as the extension's reference: T * R * S with R = [cos sin; -sin cos].
  glm::mat3 T(1, 0, 0, 0, 1, 0, offset.x, offset.y, 1);
  glm::mat3 R(std::cos(r), -std::sin(r), 0, std::sin(r), std::cos(r), 0, 0, 0, 1);
  glm::mat3 S(scale.x, 0, 0, 0, scale.y, 0, 0, 0, 1);
  return T * R * S;
}

TextureRef texture_ref(const tinygltf::Model& m, int texture, int texcoord, const tinygltf::ExtensionMap& ext) {
  TextureRef r;
  if (texture < 0 || texture >= int(m.textures.size())) return r;
  const tinygltf::Texture& t = m.textures[std::size_t(texture)];
  if (t.source < 0 || t.source >= int(m.images.size())) return r;
  r.image = t.source;
  r.texcoord = texcoord;
  r.transform = texture_transform(ext, &r.texcoord);
  if (t.sampler >= 0 && t.sampler < int(m.samplers.size())) {
    const tinygltf::Sampler& s = m.samplers[std::size_t(t.sampler)];
    r.mag_filter = std::max(0, s.magFilter);
    r.min_filter = std::max(0, s.minFilter);
    r.wrap_s = s.wrapS;
    r.wrap_t = s.wrapT;
  }
  return r;
}

glm::vec4 vec(const std::vector<double>& v, glm::vec4 fallback) {
  for (std::size_t i = 0; i < std::min<std::size_t>(4, v.size()); ++i)
    if (std::isfinite(v[i])) fallback[int(i)] = float(v[i]);
  return fallback;
}

// An image's encoded bytes: kept by the importer for external and data-URI images, or the
// bufferView's bytes for one stored in the binary chunk.
EncodedImage encoded_image(const tinygltf::Model& m, const tinygltf::Image& im) {
  EncodedImage e;
  e.name = !im.name.empty() ? im.name : im.uri;
  e.mime_type = im.mimeType;
  if (im.bufferView < 0) {
    e.bytes = im.image;
    return e;
  }
  if (im.bufferView >= int(m.bufferViews.size())) return e;
  const tinygltf::BufferView& v = m.bufferViews[std::size_t(im.bufferView)];
  if (v.buffer < 0 || v.buffer >= int(m.buffers.size())) return e;
  const std::vector<unsigned char>& b = m.buffers[std::size_t(v.buffer)].data;
  if (v.byteOffset > b.size() || v.byteLength > b.size() - v.byteOffset) return e;
  e.bytes.assign(b.begin() + std::ptrdiff_t(v.byteOffset), b.begin() + std::ptrdiff_t(v.byteOffset + v.byteLength));
  return e;
}

}  // namespace

SceneMaterials scene_materials(const Scene& scene) {
  SceneMaterials out;
  if (!scene.source) return out;
  const tinygltf::Model& m = scene.source->model;
  for (const tinygltf::Image& im : m.images) out.images.push_back(encoded_image(m, im));
  for (const tinygltf::Material& g : m.materials) {
    Material x;
    x.name = g.name;
    const tinygltf::PbrMetallicRoughness& p = g.pbrMetallicRoughness;
    x.base_color = vec(p.baseColorFactor, glm::vec4(1.0f));
    x.base_color_texture = texture_ref(m, p.baseColorTexture.index, p.baseColorTexture.texCoord, p.baseColorTexture.extensions);
    x.metallic = float(p.metallicFactor);
    x.roughness = float(p.roughnessFactor);
    x.metallic_roughness_texture =
        texture_ref(m, p.metallicRoughnessTexture.index, p.metallicRoughnessTexture.texCoord, p.metallicRoughnessTexture.extensions);
    x.normal_texture = texture_ref(m, g.normalTexture.index, g.normalTexture.texCoord, g.normalTexture.extensions);
    x.normal_scale = float(g.normalTexture.scale);
    x.occlusion_texture = texture_ref(m, g.occlusionTexture.index, g.occlusionTexture.texCoord, g.occlusionTexture.extensions);
    x.occlusion_strength = float(g.occlusionTexture.strength);
    x.emissive_texture = texture_ref(m, g.emissiveTexture.index, g.emissiveTexture.texCoord, g.emissiveTexture.extensions);
    x.emissive = glm::vec3(vec(g.emissiveFactor, glm::vec4(0.0f)));
    auto strength = g.extensions.find("KHR_materials_emissive_strength");
    if (strength != g.extensions.end() && strength->second.Has("emissiveStrength"))
      x.emissive *= float(number(strength->second.Get("emissiveStrength"), 1.0));
    x.alpha_mode = g.alphaMode == "MASK" ? AlphaMode::kMask : g.alphaMode == "BLEND" ? AlphaMode::kBlend : AlphaMode::kOpaque;
    x.alpha_cutoff = float(g.alphaCutoff);
    x.double_sided = g.doubleSided;
    out.materials.push_back(std::move(x));
  }
  return out;
}

}  // namespace pm
