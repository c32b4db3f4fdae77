// The vertex attributes a domain carries besides position, normal, TEXCOORD_0 and skin weights
// (TANGENT, COLOR_n, TEXCOORD_n, _NAME, morph target deltas): their layout in a wedge, how a new
// wedge interpolates them, and which differences are seams.
#pragma once
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "pm/scene.h"

namespace pm::detail {

// The union of the attributes of a domain's primitives, keyed by (target, name): vertex
// attributes first (by name), then each target's deltas. A wedge holds them in one flat array.
struct AttributeLayout {
  std::vector<VertexAttribute> slots;  // descriptions only (values empty)
  std::vector<uint32_t> offset;        // of each slot in a wedge's array
  uint32_t stride = 0;                 // floats per wedge
  bool empty() const { return slots.empty(); }
};

AttributeLayout attribute_layout(const std::vector<const Primitive*>& primitives);

// Per slot, the index of that attribute in p.attributes (-1: p lacks it).
std::vector<int> attribute_sources(const AttributeLayout& layout, const Primitive& p);

// Wedge v of p as a flat array (defaults where p lacks an attribute: tangent (1,0,0,1), colour 1, else 0).
std::vector<float> gather_attributes(const AttributeLayout& layout, const Primitive& p, const std::vector<int>& sources,
                                     std::size_t v);

// The morph POSITION deltas of a wedge: part of its vertex's identity (welding).
std::vector<float> position_deltas(const AttributeLayout& layout, const std::vector<float>& attrs);

// (1-t) a + t b, slot by slot; tangents re-orthogonalised to `normal` (zero: not) and renormalised
// with the handedness of the nearer end; colours clamped to [0, 1].
std::vector<float> mix_attributes(const AttributeLayout& layout, const std::vector<float>& a,
                                  const std::vector<float>& b, float t, const glm::vec3& normal);

// Two wedges of one vertex that differ in an attribute that is a seam: anything but tangent
// direction and morph NORMAL/TANGENT deltas (those follow the normal, which may crease freely).
bool attribute_seam(const AttributeLayout& layout, const std::vector<float>& a, const std::vector<float>& b);

}  // namespace pm::detail
