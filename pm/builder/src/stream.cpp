// From the collapse record (fine -> coarse) to the vertex-split stream (coarse -> fine):
// face slots and wedge ids are numbered in the order the splits bring them in.
#include <algorithm>

#include "build_internal.h"

namespace pm::detail {
namespace {

// Per split (coarse -> fine), the squared error it takes away per triangle it adds, on the lower
// convex hull of (triangles, squared error) over the levels: non-increasing, so a budget spent
// on the splits with the largest such costs first, over every domain, leaves the least summed
// squared error for its triangles (a Lagrangian split of the budget).
std::vector<float> split_costs(const Simplified& s) {
  const std::size_t n = s.ecols.size();
  // Level l (l splits applied) lacks collapses n-l .. n-1 undone: its squared error is the sum of
  // the first n - l collapses' costs; its triangles count up from the base by the removed faces.
  std::vector<double> tris(n + 1), err(n + 1);
  err[n] = 0.0;
  for (std::size_t l = n; l-- > 0;) err[l] = err[l + 1] + s.ecols[n - 1 - l].cost;
  tris[0] = 0.0;
  for (std::size_t l = 0; l < n; ++l) tris[l + 1] = tris[l] + double(s.ecols[n - 1 - l].removed_faces.size());
  std::vector<std::size_t> hull;
  for (std::size_t l = 0; l <= n; ++l) {
    while (hull.size() >= 2) {
      const std::size_t o = hull[hull.size() - 2], m = hull.back();
      if ((tris[m] - tris[o]) * (err[l] - err[o]) - (err[m] - err[o]) * (tris[l] - tris[o]) > 0.0) break;
      hull.pop_back();
    }
    hull.push_back(l);
  }
  std::vector<float> out(n, 0.0f);
  for (std::size_t k = 0; k + 1 < hull.size(); ++k) {
    const std::size_t l0 = hull[k], l1 = hull[k + 1];
    const double slope = (err[l0] - err[l1]) / std::max(tris[l1] - tris[l0], 1.0);
    for (std::size_t i = l0; i < l1; ++i) out[i] = float(std::max(0.0, slope));
  }
  return out;
}

}  // namespace

ProgressiveMesh make_stream(const Scene& scene, const Domain& domain, const Simplified& s) {
  const std::size_t n = s.ecols.size();
  const std::size_t P = domain.primitives.size();
  auto face_prim = [&](uint32_t f) { return s.wedges[s.face_wedges[f][0]].primitive; };

  // Face slots, primitive by primitive: the base faces, then the faces of each split.
  std::vector<std::vector<uint32_t>> prim_faces(P);
  for (uint32_t f = 0; f < s.face_wedges.size(); ++f)
    if (s.face_alive[f]) prim_faces[face_prim(f)].push_back(f);
  std::vector<uint32_t> base_faces(P);
  for (std::size_t p = 0; p < P; ++p) base_faces[p] = uint32_t(prim_faces[p].size());
  for (std::size_t i = 0; i < n; ++i)
    for (uint32_t f : s.ecols[n - 1 - i].removed_faces) prim_faces[face_prim(f)].push_back(f);

  ProgressiveMesh pm;
  pm.skin = domain.skin;
  pm.primitives.resize(P);
  std::vector<uint32_t> slot(s.face_wedges.size(), ~0u);
  uint32_t face_begin = 0;
  for (std::size_t p = 0; p < P; ++p) {
    PmPrimitive& pp = pm.primitives[p];
    const Primitive& src = scene.primitives[domain.primitives[p]];
    pp.mesh = src.mesh;
    pp.primitive = src.index;
    pp.material = src.material;
    pp.face_begin = face_begin;
    pp.face_count = uint32_t(prim_faces[p].size());
    pp.base_faces = base_faces[p];
    for (int source : attribute_sources(domain.attributes, src)) pp.has_attribute.push_back(source >= 0);
    for (uint32_t k = 0; k < pp.face_count; ++k) slot[prim_faces[p][k]] = face_begin + k;
    face_begin += pp.face_count;
  }

  // Wedge order: those the base mesh uses, then each split's new ones, per primitive.
  std::vector<std::vector<uint32_t>> prim_wedges(P);
  std::vector<uint32_t> local(s.wedges.size(), ~0u);
  auto activate = [&](uint32_t w) {
    if (local[w] != ~0u) return;
    std::vector<uint32_t>& list = prim_wedges[s.wedges[w].primitive];
    local[w] = uint32_t(list.size());
    list.push_back(w);
  };
  for (std::size_t p = 0; p < P; ++p)
    for (uint32_t k = 0; k < base_faces[p]; ++k)
      for (uint32_t w : s.face_wedges[prim_faces[p][k]]) activate(w);
  for (std::size_t p = 0; p < P; ++p) pm.primitives[p].base_wedges = uint32_t(prim_wedges[p].size());
  for (std::size_t i = 0; i < n; ++i) {
    const Ecol& e = s.ecols[n - 1 - i];
    for (const CornerEdit& c : e.edits) activate(c.before);
    for (uint32_t f : e.removed_faces)
      for (uint32_t w : s.face_wedges[f]) activate(w);
  }
  std::vector<uint32_t> global(s.wedges.size(), ~0u);
  uint32_t wedge_begin = 0;
  for (std::size_t p = 0; p < P; ++p) {
    pm.primitives[p].wedge_begin = wedge_begin;
    pm.primitives[p].wedge_count = uint32_t(prim_wedges[p].size());
    for (uint32_t k = 0; k < prim_wedges[p].size(); ++k) global[prim_wedges[p][k]] = wedge_begin + k;
    wedge_begin += uint32_t(prim_wedges[p].size());
  }

  const std::size_t W = wedge_begin;
  pm.influence_sets = domain.skin >= 0 ? domain.influence_sets : 0;
  pm.positions.resize(W);
  if (domain.has_normals) pm.normals.resize(W);
  if (domain.has_uvs) pm.uvs.resize(W);
  if (pm.influence_sets > 0) {
    pm.joints.resize(W);
    pm.weights.resize(W);
  }
  pm.parent.assign(W, kNoParent);
  const AttributeLayout& layout = domain.attributes;
  pm.attributes = layout.slots;
  for (VertexAttribute& a : pm.attributes) a.values.resize(W * std::size_t(a.components));
  for (uint32_t w = 0; w < s.wedges.size(); ++w) {
    uint32_t g = global[w];
    if (g == ~0u) continue;  // never referenced by any level (duplicates merged away)
    const FullWedge& fw = s.wedges[w];
    pm.positions[g] = fw.position;
    if (domain.has_normals) pm.normals[g] = fw.normal;
    if (domain.has_uvs) pm.uvs[g] = fw.uv;
    if (pm.influence_sets > 0) {
      pm.joints[g] = fw.joints;
      pm.weights[g] = fw.weights;
    }
    for (std::size_t a = 0; a < layout.slots.size(); ++a) {
      const std::size_t c = std::size_t(pm.attributes[a].components);
      std::copy_n(fw.attrs.begin() + layout.offset[a], c, pm.attributes[a].values.begin() + g * c);
    }
  }

  for (std::size_t p = 0; p < P; ++p)
    for (uint32_t k = 0; k < base_faces[p]; ++k)
      for (uint32_t w : s.face_wedges[prim_faces[p][k]]) pm.base_indices.push_back(global[w]);

  // Errors: prefix maximum over the collapses, so coarser levels never claim less error.
  std::vector<float> level_error(n);
  float running = 0.0f;
  for (std::size_t e = 0; e < n; ++e) level_error[e] = running = std::max(running, s.ecols[e].error);

  pm.corner_offsets.push_back(0);
  pm.face_offsets.push_back(0);
  for (std::size_t i = 0; i < n; ++i) {
    const Ecol& e = s.ecols[n - 1 - i];
    for (const CornerEdit& c : e.edits)
      pm.corners.push_back({3 * slot[c.face] + c.corner, global[c.after], global[c.before]});
    for (uint32_t f : e.removed_faces)
      for (uint32_t w : s.face_wedges[f]) pm.face_wedges.push_back(global[w]);
    for (auto [retired, replacement] : e.parents)
      if (global[retired] != ~0u) pm.parent[global[retired]] = global[replacement];
    pm.corner_offsets.push_back(uint32_t(pm.corners.size()));
    pm.face_offsets.push_back(uint32_t(pm.face_wedges.size() / 3));
    pm.errors.push_back(level_error[n - 1 - i]);
  }
  pm.costs = split_costs(s);
  return pm;
}

}  // namespace pm::detail
