// The plan of what is written: the inputs checked (every domain valid, each source primitive in
// one domain), then every rewritten primitive's wedges and triangles: the container's (every
// wedge, at the full level) or the chosen level's, and one per LOD fraction (one budget over
// the whole model: each fraction is a model level of the merged split order).
#include <algorithm>
#include <functional>

#include "pm/split_order.h"
#include "write_internal.h"

namespace pm::writer {
namespace {

// The wedges `prim` writes (global ids, in output order), each one's output id set in `local`
// (indexed from the primitive's first wedge): all of them, or (`compact`) those its `corners`
// live corners `tri` use, in PM order.
std::vector<uint32_t> output_wedges(const PmPrimitive& prim, const uint32_t* tri, std::size_t corners, bool compact,
                                    std::vector<uint32_t>& local) {
  std::vector<uint32_t> wedges;  // global ids, in output order
  if (compact) {
    for (std::size_t c = 0; c < corners; ++c) local[tri[c] - prim.wedge_begin] = 0;
    for (uint32_t w = 0; w < prim.wedge_count; ++w)
      if (local[w] == 0) {
        local[w] = uint32_t(wedges.size());
        wedges.push_back(prim.wedge_begin + w);
      }
  } else {
    for (uint32_t w = 0; w < prim.wedge_count; ++w) {
      local[w] = w;
      wedges.push_back(prim.wedge_begin + w);
    }
  }
  return wedges;
}

// Carried attribute `from`'s description, with the values of `wedges`.
VertexAttribute gather_attribute(const VertexAttribute& from, const std::vector<uint32_t>& wedges) {
  VertexAttribute attr;
  attr.name = from.name;
  attr.target = from.target;
  attr.kind = from.kind;
  attr.components = from.components;
  attr.component_type = from.component_type;
  attr.normalized = from.normalized;
  const std::size_t c = std::size_t(attr.components);
  attr.values.resize(wedges.size() * c);
  for (std::size_t i = 0; i < wedges.size(); ++i)
    std::copy_n(from.values.begin() + wedges[i] * c, c, attr.values.begin() + i * c);
  return attr;
}

// Primitive p of `pm` at the level `lm`: every wedge of the primitive (`compact` false, the
// container) or only the wedges its live faces use, renumbered in PM order (discrete levels).
PrimitiveOut primitive_out(const ProgressiveMesh& pm, std::size_t p, const LevelMesh& lm, bool compact) {
  const PmPrimitive& prim = pm.primitives[p];
  const uint32_t* tri = lm.indices.data() + 3 * std::size_t(prim.face_begin);
  const std::size_t corners = 3 * std::size_t(lm.active_faces[p]);
  std::vector<uint32_t> local(prim.wedge_count, kNoParent);
  const std::vector<uint32_t> wedges = output_wedges(prim, tri, corners, compact, local);
  PrimitiveOut out;
  out.influence_sets = pm.influence_sets;
  auto gather = [&](const auto& from, auto& to) {
    if (from.empty()) return;
    to.resize(wedges.size());
    for (std::size_t i = 0; i < wedges.size(); ++i) to[i] = from[wedges[i]];
  };
  gather(pm.positions, out.positions);
  gather(pm.normals, out.normals);
  gather(pm.uvs, out.uvs);
  if (pm.influence_sets > 0) {
    gather(pm.joints, out.joints);
    gather(pm.weights, out.weights);
  }
  for (std::size_t a = 0; a < pm.attributes.size(); ++a)
    if (a >= prim.has_attribute.size() || prim.has_attribute[a])
      out.attributes.push_back(gather_attribute(pm.attributes[a], wedges));
  out.indices.resize(corners);
  for (std::size_t c = 0; c < corners; ++c) out.indices[c] = local[tri[c] - prim.wedge_begin];
  return out;
}

void check_domain(const WriteInputs& in, std::size_t d, std::set<Key>& seen) {
  const tinygltf::Model& src = in.scene.source->model;
  const ProgressiveMesh& pm = in.result.domains[d];
  auto valid = validate(pm);
  if (!valid) fail("domains[", d, "]: ", valid.error().message);
  if (in.mode == Mode::kSingleLevel && in.levels[d] > pm.vsplit_count())
    fail("levels[", d, "]: ", in.levels[d], " > vsplit count ", pm.vsplit_count());
  for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
    const PmPrimitive& prim = pm.primitives[p];
    if (prim.mesh < 0 || std::size_t(prim.mesh) >= src.meshes.size() || prim.primitive < 0 ||
        std::size_t(prim.primitive) >= src.meshes[prim.mesh].primitives.size())
      fail("domains[", d, "].primitives[", p, "]: mesh ", prim.mesh, " primitive ", prim.primitive,
           " not in the source document");
    if (!seen.insert({prim.mesh, prim.primitive}).second)
      fail("domains[", d, "].primitives[", p, "]: mesh ", prim.mesh, " primitive ", prim.primitive,
           " belongs to two domains");
    if (prim.face_count == 0) fail("domains[", d, "].primitives[", p, "]: no faces");
  }
}

}  // namespace

void check_inputs(const WriteInputs& in) {
  if (!in.scene.source) fail("scene has no source document (load it with load_scene)");
  if (in.mode == Mode::kSingleLevel && in.levels.size() != in.result.domains.size())
    fail("levels: ", in.levels.size(), " levels for ", in.result.domains.size(), " domains");
  std::set<Key> seen;
  for (std::size_t d = 0; d < in.result.domains.size(); ++d) check_domain(in, d, seen);
  for (float f : in.options.lods)
    if (!(f > 0.0f && f <= 1.0f)) fail("lods: fraction ", f, " not in (0, 1]");
}

WritePlan plan_primitives(const WriteInputs& in) {
  WritePlan plan;
  plan.fractions = in.options.lods;
  std::sort(plan.fractions.begin(), plan.fractions.end(), std::greater<float>());
  plan.lod_out.resize(plan.fractions.size());
  const SplitOrder order(in.result.domains);
  std::vector<std::size_t> lod_levels;
  for (float f : plan.fractions) lod_levels.push_back(order.level_with_fraction(f));
  // The container's primitives hold every wedge, a level's (and a streamable container's) only
  // the wedges it draws.
  const bool container = in.mode == Mode::kContainer && !in.options.streamable;
  for (std::size_t d = 0; d < in.result.domains.size(); ++d) {
    const ProgressiveMesh& pm = in.result.domains[d];
    LevelMesh lm = level_mesh(pm, in.mode == Mode::kContainer ? pm.vsplit_count() : in.levels[d]);
    for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
      Key key{pm.primitives[p].mesh, pm.primitives[p].primitive};
      plan.out[key] = primitive_out(pm, p, lm, !container);
      plan.touched_meshes.insert(key.first);
    }
    for (std::size_t k = 0; k < plan.fractions.size(); ++k) {
      LevelMesh lod = level_mesh(pm, order.domain_level(d, lod_levels[k]));
      for (std::size_t p = 0; p < pm.primitives.size(); ++p)
        plan.lod_out[k][{pm.primitives[p].mesh, pm.primitives[p].primitive}] = primitive_out(pm, p, lod, true);
    }
  }
  return plan;
}

}  // namespace pm::writer
