#include "pm/wedge_attributes.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

namespace pm::detail {
namespace {

float default_value(const VertexAttribute& a, int component) {
  if (a.kind == AttributeKind::kColor) return 1.0f;
  if (a.kind == AttributeKind::kTangent) return component == 0 || component == 3 ? 1.0f : 0.0f;
  return 0.0f;
}

bool is_morph_direction(const VertexAttribute& a) {
  return a.kind == AttributeKind::kMorph && (a.name == "NORMAL" || a.name == "TANGENT");
}

}  // namespace

AttributeLayout attribute_layout(const std::vector<const Primitive*>& primitives) {
  // (target, name) orders vertex attributes (target -1) first, then targets in order.
  std::map<std::pair<int, std::string>, VertexAttribute> all;
  for (const Primitive* p : primitives)
    for (const VertexAttribute& a : p->attributes) {
      auto [it, fresh] = all.try_emplace({a.target, a.name});
      VertexAttribute& slot = it->second;
      if (fresh) {
        slot = a;
        slot.values.clear();
      } else {
        slot.components = std::max(slot.components, a.components);
      }
    }
  AttributeLayout layout;
  for (auto& [key, a] : all) {
    layout.offset.push_back(layout.stride);
    layout.stride += uint32_t(a.components);
    layout.slots.push_back(std::move(a));
  }
  return layout;
}

std::vector<int> attribute_sources(const AttributeLayout& layout, const Primitive& p) {
  std::vector<int> sources(layout.slots.size(), -1);
  for (std::size_t s = 0; s < layout.slots.size(); ++s)
    for (std::size_t i = 0; i < p.attributes.size(); ++i)
      if (p.attributes[i].target == layout.slots[s].target && p.attributes[i].name == layout.slots[s].name)
        sources[s] = int(i);
  return sources;
}

std::vector<float> gather_attributes(const AttributeLayout& layout, const Primitive& p, const std::vector<int>& sources,
                                     std::size_t v) {
  std::vector<float> out(layout.stride);
  for (std::size_t s = 0; s < layout.slots.size(); ++s) {
    const VertexAttribute& slot = layout.slots[s];
    const VertexAttribute* src = sources[s] >= 0 ? &p.attributes[std::size_t(sources[s])] : nullptr;
    for (int c = 0; c < slot.components; ++c) {
      float x = default_value(slot, c);
      if (src && c < src->components) x = src->values[v * std::size_t(src->components) + std::size_t(c)];
      out[layout.offset[s] + std::size_t(c)] = x;
    }
  }
  return out;
}

std::vector<float> position_deltas(const AttributeLayout& layout, const std::vector<float>& attrs) {
  std::vector<float> out;
  for (std::size_t s = 0; s < layout.slots.size(); ++s)
    if (layout.slots[s].kind == AttributeKind::kMorph && layout.slots[s].name == "POSITION")
      out.insert(out.end(), attrs.begin() + layout.offset[s], attrs.begin() + layout.offset[s] + layout.slots[s].components);
  return out;
}

std::vector<float> mix_attributes(const AttributeLayout& layout, const std::vector<float>& a,
                                  const std::vector<float>& b, float t, const glm::vec3& normal) {
  std::vector<float> out(layout.stride);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = (1.0f - t) * a[i] + t * b[i];
  for (std::size_t s = 0; s < layout.slots.size(); ++s) {
    const VertexAttribute& slot = layout.slots[s];
    float* x = out.data() + layout.offset[s];
    if (slot.kind == AttributeKind::kColor) {
      for (int c = 0; c < slot.components; ++c) x[c] = std::clamp(x[c], 0.0f, 1.0f);
    } else if (slot.kind == AttributeKind::kTangent && slot.components >= 3) {
      const float* near = t < 0.5f ? a.data() + layout.offset[s] : b.data() + layout.offset[s];
      glm::vec3 tangent(x[0], x[1], x[2]);
      const float nn = glm::dot(normal, normal);
      if (nn > 0.0f) tangent -= normal * (glm::dot(normal, tangent) / nn);
      const float len = glm::length(tangent);
      if (len > 1e-12f && std::isfinite(len))
        tangent /= len;
      else
        tangent = glm::vec3(near[0], near[1], near[2]);  // the ends cancel (or lie along the normal)
      x[0] = tangent.x;
      x[1] = tangent.y;
      x[2] = tangent.z;
      if (slot.components == 4) x[3] = near[3];
    }
  }
  return out;
}

bool attribute_seam(const AttributeLayout& layout, const std::vector<float>& a, const std::vector<float>& b) {
  for (std::size_t s = 0; s < layout.slots.size(); ++s) {
    const VertexAttribute& slot = layout.slots[s];
    const uint32_t o = layout.offset[s];
    if (is_morph_direction(slot)) continue;
    if (slot.kind == AttributeKind::kTangent) {
      if (slot.components == 4 && (a[o + 3] < 0.0f) != (b[o + 3] < 0.0f)) return true;
      continue;
    }
    for (int c = 0; c < slot.components; ++c)
      if (a[o + std::size_t(c)] != b[o + std::size_t(c)]) return true;
  }
  return false;
}

}  // namespace pm::detail
