#include "pm/progressive_mesh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace pm {
namespace {

// Throws "field[index]: what" as a Failure; validate() turns it into an Error at its boundary.
template <class... Args>
[[noreturn]] void fail(const Args&... parts) {
  std::ostringstream s;
  (s << ... << parts);
  throw Failure(s.str());
}

// Index of the primitive whose [begin, begin + count) range holds `x`, or -1. `begin` of one
// primitive equals the end of the previous one (checked before this is used), so the last
// primitive starting at or before x is the only candidate (empty ranges share a begin with the
// next non-empty one, which upper_bound picks).
template <class Begin, class Count>
int owner(const std::vector<PmPrimitive>& prims, uint64_t x, Begin begin, Count count) {
  auto it = std::upper_bound(prims.begin(), prims.end(), x,
                             [&](uint64_t v, const PmPrimitive& p) { return v < begin(p); });
  if (it == prims.begin()) return -1;
  --it;
  if (x >= uint64_t(begin(*it)) + count(*it)) return -1;
  return int(it - prims.begin());
}

int slot_owner(const std::vector<PmPrimitive>& prims, uint64_t slot) {
  return owner(prims, slot, [](const PmPrimitive& p) { return p.face_begin; },
               [](const PmPrimitive& p) { return p.face_count; });
}

bool in_wedges(const PmPrimitive& p, uint32_t w) {
  return w >= p.wedge_begin && uint64_t(w) < uint64_t(p.wedge_begin) + p.wedge_count;
}

void check_primitives(const ProgressiveMesh& pm) {
  const auto& prims = pm.primitives;
  if (prims.empty()) fail("primitives: empty");
  // LodState keeps a 16-bit primitive id per split face.
  if (prims.size() > 0xffff) fail("primitives: ", prims.size(), " primitives (at most 65535)");
  uint64_t wedges = 0, faces = 0;
  for (std::size_t i = 0; i < prims.size(); ++i) {
    const PmPrimitive& p = prims[i];
    if (p.wedge_begin != wedges)
      fail("primitives[", i, "].wedge_begin: ", p.wedge_begin, " (expected ", wedges, ")");
    if (p.face_begin != faces)
      fail("primitives[", i, "].face_begin: ", p.face_begin, " (expected ", faces, ")");
    if (p.base_wedges > p.wedge_count)
      fail("primitives[", i, "].base_wedges: ", p.base_wedges, " > wedge_count ", p.wedge_count);
    if (p.base_faces > p.face_count)
      fail("primitives[", i, "].base_faces: ", p.base_faces, " > face_count ", p.face_count);
    wedges += p.wedge_count;
    faces += p.face_count;
  }
  if (wedges != pm.wedge_count())
    fail("primitives: wedge counts sum to ", wedges, " but positions has ", pm.wedge_count());
  // Corner ids (3 * slot + k) are uint32.
  if (3 * faces > std::numeric_limits<uint32_t>::max())
    fail("primitives: ", faces, " face slots overflow 32-bit corner ids");
}

void check_wedges(const ProgressiveMesh& pm) {
  const std::size_t n = pm.wedge_count();
  if (!pm.normals.empty() && pm.normals.size() != n)
    fail("normals: ", pm.normals.size(), " entries for ", n, " wedges");
  if (!pm.uvs.empty() && pm.uvs.size() != n) fail("uvs: ", pm.uvs.size(), " entries for ", n, " wedges");
  if (pm.parent.size() != n) fail("parent: ", pm.parent.size(), " entries for ", n, " wedges");
  for (std::size_t a = 0; a < pm.attributes.size(); ++a) {
    const VertexAttribute& attr = pm.attributes[a];
    if (attr.components < 1 || attr.components > 4)
      fail("attributes[", a, "] (", attr.name, "): ", attr.components, " components (expected 1 .. 4)");
    if (attr.values.size() != n * std::size_t(attr.components))
      fail("attributes[", a, "] (", attr.name, "): ", attr.values.size(), " values for ", n, " wedges of ",
           attr.components);
  }
  for (std::size_t i = 0; i < pm.primitives.size(); ++i)
    if (!pm.primitives[i].has_attribute.empty() && pm.primitives[i].has_attribute.size() != pm.attributes.size())
      fail("primitives[", i, "].has_attribute: ", pm.primitives[i].has_attribute.size(), " entries for ",
           pm.attributes.size(), " attributes");
  for (std::size_t w = 0; w < n; ++w)
    if (pm.parent[w] != kNoParent && pm.parent[w] >= n)
      fail("parent[", w, "]: wedge ", pm.parent[w], " out of range (", n, " wedges)");

  if (pm.influence_sets < 0 || pm.influence_sets > kMaxInfluenceSets)
    fail("influence_sets: ", pm.influence_sets, " (expected 0 .. ", kMaxInfluenceSets, ")");
  const std::size_t expected = pm.influence_sets > 0 ? n : 0;
  if (pm.joints.size() != expected)
    fail("joints: ", pm.joints.size(), " entries (expected ", expected, ")");
  if (pm.weights.size() != expected)
    fail("weights: ", pm.weights.size(), " entries (expected ", expected, ")");
  const int used = 4 * pm.influence_sets;
  for (std::size_t w = 0; w < pm.weights.size(); ++w) {
    // Sound: the used slots finite and >= 0, the others zero (of either sign, which adds nothing
    // to the sum). Otherwise the first bad slot is found for the message.
    const WeightSet& x = pm.weights[w];
    bool sound = true;
    double sum = 0.0;
    for (int k = 0; k < used; ++k) {
      sound &= x[k] >= 0.0f && x[k] <= std::numeric_limits<float>::max();
      sum += x[k];
    }
    for (int k = used; k < kMaxInfluences; ++k) sound &= x[k] == 0.0f;
    if (!sound)
      for (int k = 0; k < kMaxInfluences; ++k) {
        if (!std::isfinite(x[k]) || x[k] < 0.0f) fail("weights[", w, "][", k, "]: ", x[k], " (must be finite and >= 0)");
        if (k >= used && x[k] != 0.0f)
          fail("weights[", w, "][", k, "]: ", x[k], " in a slot past influence_sets ", pm.influence_sets);
      }
    if (std::abs(sum - 1.0) > 1e-3) fail("weights[", w, "]: sum ", sum, " (expected 1 within 1e-3)");
  }
}

void check_offsets(const std::vector<uint32_t>& offsets, const char* name, std::size_t splits,
                   std::size_t end, const char* end_name) {
  if (offsets.size() != splits + 1)
    fail(name, ": ", offsets.size(), " entries (expected vsplit count + 1 = ", splits + 1, ")");
  if (offsets[0] != 0) fail(name, "[0]: ", offsets[0], " (expected 0)");
  for (std::size_t i = 1; i < offsets.size(); ++i)
    if (offsets[i] < offsets[i - 1])
      fail(name, "[", i, "]: ", offsets[i], " < ", name, "[", i - 1, "] = ", offsets[i - 1]);
  if (offsets.back() != end)
    fail(name, "[", splits, "]: ", offsets.back(), " (expected ", end_name, " = ", end, ")");
}

void check_stream(const ProgressiveMesh& pm) {
  const auto& prims = pm.primitives;
  const std::size_t splits = pm.vsplit_count();
  const std::size_t n = pm.wedge_count();

  // errors (one per split) and costs (none or one per split): finite, >= 0, non-increasing.
  auto check_non_increasing = [](const std::vector<float>& v, std::size_t count, const char* name) {
    for (std::size_t i = 0; i < count; ++i) {
      const float e = v[i];
      if (!std::isfinite(e) || e < 0.0f) fail(name, "[", i, "]: ", e, " (must be finite and >= 0)");
      if (i > 0 && e > v[i - 1])
        fail(name, "[", i, "]: ", e, " > ", name, "[", i - 1, "] = ", v[i - 1], " (must be non-increasing)");
    }
  };
  check_non_increasing(pm.errors, splits, "errors");
  if (!pm.costs.empty() && pm.costs.size() != splits)
    fail("costs: ", pm.costs.size(), " entries (expected none or one per split, ", splits, ")");
  check_non_increasing(pm.costs, pm.costs.size(), "costs");

  uint64_t base_faces = 0;
  for (const PmPrimitive& p : prims) base_faces += p.base_faces;
  if (pm.base_indices.size() != 3 * base_faces)
    fail("base_indices: ", pm.base_indices.size(), " entries (expected 3 * ", base_faces, " base faces)");

  check_offsets(pm.corner_offsets, "corner_offsets", splits, pm.corners.size(), "corners size");
  if (pm.face_wedges.size() % 3 != 0) fail("face_wedges: size ", pm.face_wedges.size(), " not a multiple of 3");
  check_offsets(pm.face_offsets, "face_offsets", splits, pm.face_wedges.size() / 3, "face_wedges size / 3");

  // Every face's three wedges exist and lie in one primitive (the first wedge's: the primitives
  // tile the wedges, checked above, so a wedge inside its range has no other owner).
  std::vector<uint16_t> face_prim(pm.face_wedges.size() / 3);
  for (std::size_t f = 0; f < face_prim.size(); ++f) {
    int p = -1;
    for (int k = 0; k < 3; ++k) {
      uint32_t w = pm.face_wedges[3 * f + k];
      if (w >= n) fail("face_wedges[", 3 * f + k, "]: wedge ", w, " out of range (", n, " wedges)");
      if (k == 0) p = pm.primitive_of_wedge(w);
      else if (!in_wedges(prims[p], w))
        fail("face_wedges[", 3 * f + k, "]: wedge ", w, " is in primitive ", pm.primitive_of_wedge(w),
             " but the face starts in primitive ", p);
    }
    face_prim[f] = uint16_t(p);
  }

  // Simulate the live index buffer from the base mesh to the finest level.
  std::vector<uint32_t> indices(3 * std::size_t(pm.face_count()), 0);
  std::vector<uint32_t> active(prims.size());
  std::size_t b = 0;
  for (std::size_t p = 0; p < prims.size(); ++p) {
    active[p] = prims[p].base_faces;
    for (std::size_t j = 0; j < 3 * std::size_t(prims[p].base_faces); ++j, ++b) {
      uint32_t w = pm.base_indices[b];
      if (!in_wedges(prims[p], w))
        fail("base_indices[", b, "]: wedge ", w, " outside primitive ", p, " [", prims[p].wedge_begin, ", ",
                    uint64_t(prims[p].wedge_begin) + prims[p].wedge_count, ")");
      indices[3 * std::size_t(prims[p].face_begin) + j] = w;
    }
  }

  for (std::size_t i = 0; i < splits; ++i) {
    // Corner changes address faces live before this split adds its own, so the order in which a
    // walker applies the two halves does not matter.
    for (uint32_t c = pm.corner_offsets[i]; c < pm.corner_offsets[i + 1]; ++c) {
      const CornerChange& ch = pm.corners[c];
      uint64_t slot = ch.corner / 3;
      int p = slot_owner(prims, slot);
      if (p < 0 || slot >= uint64_t(prims[p].face_begin) + active[p])
        fail("corners[", c, "].corner: ", ch.corner, " is not in a live face slot at split ", i);
      if (!in_wedges(prims[p], ch.coarse))
        fail("corners[", c, "].coarse: wedge ", ch.coarse, " outside primitive ", p, " (split ", i, ")");
      if (!in_wedges(prims[p], ch.fine))
        fail("corners[", c, "].fine: wedge ", ch.fine, " outside primitive ", p, " (split ", i, ")");
      if (indices[ch.corner] != ch.coarse)
        fail("corners[", c, "].coarse: wedge ", ch.coarse, " but corner ", ch.corner, " holds wedge ",
                    indices[ch.corner], " at split ", i);
      indices[ch.corner] = ch.fine;
    }
    for (uint32_t f = pm.face_offsets[i]; f < pm.face_offsets[i + 1]; ++f) {
      int p = face_prim[f];
      if (active[p] >= prims[p].face_count)
        fail("face_wedges[", 3 * std::size_t(f), "]: face ", f, " of split ", i, " overflows primitive ", p,
                    " (face_count ", prims[p].face_count, ")");
      std::size_t slot = std::size_t(prims[p].face_begin) + active[p]++;
      for (int k = 0; k < 3; ++k) indices[3 * slot + k] = pm.face_wedges[3 * std::size_t(f) + k];
    }
  }
  for (std::size_t p = 0; p < prims.size(); ++p)
    if (active[p] != prims[p].face_count)
      fail("primitives[", p, "].face_count: ", prims[p].face_count, " but the finest level fills ", active[p],
                  " slots");
}

}  // namespace

std::size_t ProgressiveMesh::face_count() const {
  std::size_t n = 0;
  for (const PmPrimitive& p : primitives) n += p.face_count;
  return n;
}

std::size_t ProgressiveMesh::base_face_count() const {
  std::size_t n = 0;
  for (const PmPrimitive& p : primitives) n += p.base_faces;
  return n;
}

int ProgressiveMesh::primitive_of_wedge(uint32_t w) const {
  return owner(primitives, w, [](const PmPrimitive& p) { return p.wedge_begin; },
               [](const PmPrimitive& p) { return p.wedge_count; });
}

std::vector<glm::vec4> wedge_tangents(const ProgressiveMesh& pm) {
  std::vector<glm::vec4> out;
  for (std::size_t a = 0; a < pm.attributes.size(); ++a) {
    const VertexAttribute& t = pm.attributes[a];
    if (t.target >= 0 || t.kind != AttributeKind::kTangent || t.components != 4 || t.values.size() != 4 * pm.wedge_count())
      continue;
    out.assign(pm.wedge_count(), glm::vec4(0.0f));
    for (const PmPrimitive& p : pm.primitives) {
      if (a < p.has_attribute.size() && !p.has_attribute[a]) continue;
      for (uint32_t w = p.wedge_begin; w < p.wedge_begin + p.wedge_count; ++w)
        out[w] = glm::vec4(t.values[4 * w], t.values[4 * w + 1], t.values[4 * w + 2], t.values[4 * w + 3]);
    }
    break;
  }
  return out;
}

Expected<bool> validate(const ProgressiveMesh& pm) {
  try {
    check_primitives(pm);
    check_wedges(pm);
    check_stream(pm);
  } catch (const Failure& f) {
    return Error{std::string("progressive mesh: ") + f.what()};
  }
  return true;
}

LevelMesh level_mesh(const ProgressiveMesh& pm, std::size_t level) {
  const auto& prims = pm.primitives;
  LevelMesh out;
  out.indices.assign(3 * pm.face_count(), 0);
  out.active_faces.resize(prims.size());
  std::size_t b = 0;
  for (std::size_t p = 0; p < prims.size(); ++p) {
    out.active_faces[p] = prims[p].base_faces;
    std::copy_n(pm.base_indices.begin() + b, 3 * std::size_t(prims[p].base_faces),
                out.indices.begin() + 3 * std::size_t(prims[p].face_begin));
    b += 3 * std::size_t(prims[p].base_faces);
  }
  level = std::min(level, pm.vsplit_count());
  for (std::size_t i = 0; i < level; ++i) {
    for (uint32_t c = pm.corner_offsets[i]; c < pm.corner_offsets[i + 1]; ++c)
      out.indices[pm.corners[c].corner] = pm.corners[c].fine;
    for (uint32_t f = pm.face_offsets[i]; f < pm.face_offsets[i + 1]; ++f) {
      const uint32_t* w = &pm.face_wedges[3 * std::size_t(f)];
      std::size_t p = std::size_t(pm.primitive_of_wedge(w[0]));
      std::size_t slot = std::size_t(prims[p].face_begin) + out.active_faces[p]++;
      std::copy_n(w, 3, out.indices.begin() + 3 * slot);
    }
  }
  return out;
}

}  // namespace pm
