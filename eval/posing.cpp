#include "eval/posing.h"

#include <algorithm>
#include <limits>

namespace pm::eval {

namespace {

// Appends n vertices of glTF mesh `mesh` whose target k has POSITION deltas delta(k) (null: none).
template <class Delta>
void add_morph(SkinnedMesh& out, std::size_t n, int mesh, std::size_t targets, Delta delta) {
  if (out.targets.size() < targets) out.targets.resize(targets, std::vector<glm::vec3>(out.mesh.size(), glm::vec3(0.0f)));
  for (std::size_t k = 0; k < out.targets.size(); ++k) {
    const float* d = delta(k);
    for (std::size_t v = 0; v < n; ++v)
      out.targets[k].push_back(d ? glm::vec3(d[3 * v], d[3 * v + 1], d[3 * v + 2]) : glm::vec3(0.0f));
  }
  out.mesh.insert(out.mesh.end(), n, mesh);
}

std::size_t target_count(const std::vector<VertexAttribute>& attributes) {
  std::size_t n = 0;
  for (const VertexAttribute& a : attributes)
    if (a.target >= 0 && a.name == "POSITION" && a.components == 3) n = std::max(n, std::size_t(a.target) + 1);
  return n;
}

}  // namespace

MorphWeights morph_weights(const Scene& scene, const PoseSpec& pose) {
  MorphWeights out;
  for (const Primitive& p : scene.primitives) {
    if (p.mesh < 0) continue;
    if (out.size() <= std::size_t(p.mesh)) out.resize(std::size_t(p.mesh) + 1);
    if (out[std::size_t(p.mesh)].empty()) out[std::size_t(p.mesh)] = pose_morph_weights(scene, p.node, pose);
  }
  return out;
}

SkinnedMesh domain_mesh(const Scene& scene, int skin) {
  SkinnedMesh out;
  int sets = 0;
  for (const Primitive& p : scene.primitives) {
    if (p.skin != skin) continue;
    const uint32_t offset = uint32_t(out.positions.size());
    const std::size_t n = p.positions.size();
    add_morph(out, n, p.mesh, target_count(p.attributes), [&](std::size_t k) -> const float* {
      for (const VertexAttribute& a : p.attributes)
        if (a.target == int(k) && a.name == "POSITION" && a.components == 3) return a.values.data();
      return nullptr;
    });
    out.positions.insert(out.positions.end(), p.positions.begin(), p.positions.end());
    // Missing skin data (a static primitive, or a malformed one) becomes zero slots.
    for (std::size_t i = 0; i < n; ++i) {
      out.joints.push_back(i < p.joints.size() ? p.joints[i] : JointSet{});
      out.weights.push_back(i < p.weights.size() ? p.weights[i] : WeightSet{});
    }
    for (uint32_t index : p.indices) out.indices.push_back(index + offset);
    sets = std::max(sets, p.influence_sets);
  }
  out.influences = skin < 0 ? 4 * sets : std::max(4, 4 * sets);
  return out;
}

SkinnedMesh level_mesh(const ProgressiveMesh& pm, const LodState& state) {
  SkinnedMesh out;
  out.influences = pm.skin < 0 ? 4 * pm.influence_sets : std::max(4, 4 * pm.influence_sets);
  // Only the wedges the live faces use, renumbered in first-use order.
  constexpr uint32_t kUnused = std::numeric_limits<uint32_t>::max();
  std::vector<uint32_t> remap(pm.wedge_count(), kUnused);
  const std::vector<uint32_t>& indices = state.indices();
  std::vector<const VertexAttribute*> deltas;
  for (const VertexAttribute& a : pm.attributes)
    if (a.target >= 0 && a.name == "POSITION" && a.components == 3) {
      if (deltas.size() <= std::size_t(a.target)) deltas.resize(std::size_t(a.target) + 1, nullptr);
      deltas[std::size_t(a.target)] = &a;
    }
  out.targets.resize(deltas.size());
  for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
    const std::size_t begin = 3 * std::size_t(pm.primitives[p].face_begin);
    const std::size_t end = begin + 3 * std::size_t(state.active_faces(p));
    for (std::size_t k = begin; k < end && k < indices.size(); ++k) {
      const uint32_t w = indices[k];  // global wedge id
      if (w >= remap.size()) continue;
      if (remap[w] == kUnused) {
        remap[w] = uint32_t(out.positions.size());
        out.positions.push_back(pm.positions[w]);
        out.joints.push_back(w < pm.joints.size() ? pm.joints[w] : JointSet{});
        out.weights.push_back(w < pm.weights.size() ? pm.weights[w] : WeightSet{});
        if (!deltas.empty()) out.mesh.push_back(pm.primitives[p].mesh);
        for (std::size_t k = 0; k < deltas.size(); ++k) {
          const bool has = deltas[k] && (pm.primitives[p].has_attribute.empty() ||
                                         pm.primitives[p].has_attribute[std::size_t(deltas[k] - pm.attributes.data())]);
          out.targets[k].push_back(has ? glm::vec3(deltas[k]->values[3 * w], deltas[k]->values[3 * w + 1],
                                                   deltas[k]->values[3 * w + 2])
                                       : glm::vec3(0.0f));
        }
      }
      out.indices.push_back(remap[w]);
    }
  }
  out.indices.resize(out.indices.size() / 3 * 3);  // only whole triangles if a wedge was skipped
  return out;
}

TriangleMesh pose(const SkinnedMesh& mesh, const std::vector<glm::mat4>& joint_matrices, const MorphWeights& morph) {
  TriangleMesh out;
  out.indices = mesh.indices;
  std::vector<glm::vec3> positions = mesh.positions;
  if (!morph.empty() && mesh.mesh.size() == positions.size())
    for (std::size_t v = 0; v < positions.size(); ++v) {
      const int m = mesh.mesh[v];
      if (m < 0 || std::size_t(m) >= morph.size()) continue;
      const std::vector<float>& w = morph[std::size_t(m)];
      for (std::size_t k = 0; k < w.size() && k < mesh.targets.size(); ++k)
        if (w[k] != 0.0f && v < mesh.targets[k].size()) positions[v] += w[k] * mesh.targets[k][v];
    }
  if (joint_matrices.empty() || mesh.influences <= 0) {
    out.positions = std::move(positions);
    return out;
  }
  const int influences = std::min(mesh.influences, kMaxInfluences);
  out.positions.resize(mesh.positions.size());
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const glm::vec4 x(positions[v], 1.0f);
    if (v >= mesh.weights.size() || v >= mesh.joints.size()) {
      out.positions[v] = positions[v];
      continue;
    }
    // Sum of weighted joint matrices applied once: weights as stored, not renormalised.
    glm::mat4 blend(0.0f);
    for (int k = 0; k < influences; ++k) {
      const float w = mesh.weights[v][k];
      const uint16_t j = mesh.joints[v][k];
      if (w == 0.0f || j >= joint_matrices.size()) continue;
      blend += w * joint_matrices[j];
    }
    out.positions[v] = glm::vec3(blend * x);
  }
  return out;
}

}  // namespace pm::eval
