#include "eval/posing.h"

#include <algorithm>
#include <limits>

namespace pm::eval {

SkinnedMesh domain_mesh(const Scene& scene, int skin) {
  SkinnedMesh out;
  int sets = 0;
  for (const Primitive& p : scene.primitives) {
    if (p.skin != skin) continue;
    const uint32_t offset = uint32_t(out.positions.size());
    const std::size_t n = p.positions.size();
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
      }
      out.indices.push_back(remap[w]);
    }
  }
  out.indices.resize(out.indices.size() / 3 * 3);  // only whole triangles if a wedge was skipped
  return out;
}

TriangleMesh pose(const SkinnedMesh& mesh, const std::vector<glm::mat4>& joint_matrices) {
  TriangleMesh out;
  out.indices = mesh.indices;
  if (joint_matrices.empty() || mesh.influences <= 0) {
    out.positions = mesh.positions;
    return out;
  }
  const int influences = std::min(mesh.influences, kMaxInfluences);
  out.positions.resize(mesh.positions.size());
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const glm::vec4 x(mesh.positions[v], 1.0f);
    if (v >= mesh.weights.size() || v >= mesh.joints.size()) {
      out.positions[v] = mesh.positions[v];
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
