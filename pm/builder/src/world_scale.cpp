// World units for a domain's errors: a static mesh's are in mesh units, stretched by its node's
// world matrix (the largest stretch over the rest pose and every training frame); a skinned mesh
// is costed in poses that are in the world already, the bind pose scaled like the rest pose.
#include <algorithm>
#include <cmath>

#include "build_internal.h"
#include "pm/poses.h"
#include "pm/skeleton.h"

namespace pm::detail {
namespace {

// Spectral norm of m's linear part: sqrt of the largest eigenvalue of A^T A, by power iteration
// from A's longest column (never below that column's length).
double stretch(const glm::mat4& m) {
  const glm::dmat3 a(m);
  const glm::dmat3 ata = glm::transpose(a) * a;
  int longest = 0;
  for (int c = 1; c < 3; ++c)
    if (glm::length(a[c]) > glm::length(a[longest])) longest = c;
  double column = glm::length(a[longest]);
  if (!(column > 0.0) || !std::isfinite(column)) return 0.0;  // the caller falls back to 1
  glm::dvec3 v(0.0);
  v[longest] = 1.0;
  double lambda = column * column;
  for (int i = 0; i < 32; ++i) {
    glm::dvec3 w = ata * v;
    double n = glm::length(w);
    if (!(n > 0.0)) break;
    v = w / n;
    lambda = n;
  }
  return std::max(column, std::sqrt(lambda));
}

}  // namespace

std::vector<std::vector<glm::mat4>> scale_poses(const Scene& scene, const std::vector<PoseSpec>& poses) {
  // Extreme poses only rotate joints, which stretches nothing.
  std::vector<std::vector<glm::mat4>> globals = {global_transforms(scene, rest_pose(scene))};
  for (const PoseSpec& p : poses)
    if (p.kind == PoseSpec::Kind::kFrame) globals.push_back(global_transforms(scene, sample_clip(scene, p.clip, p.time)));
  return globals;
}

double world_scale(const Scene& scene, const Domain& d, const std::vector<std::vector<glm::mat4>>& globals) {
  // Skinned: costed in its training poses, which J_j = G(joint_j) * IBM_j put in the world (the
  // bind pose too, see bind_pose_scale): its errors are world units already. The mesh node's own
  // transform never applies to a skinned mesh.
  if (d.skin >= 0) return 1.0;
  // Static: the node that instances the mesh (the first one, as the importer records it).
  const int node = scene.primitives[std::size_t(d.primitives.front())].node;
  if (node < 0) return 1.0;
  double scale = 0.0;
  for (const auto& g : globals) scale = std::max(scale, stretch(g[std::size_t(node)]));
  return scale > 0.0 && std::isfinite(scale) ? scale : 1.0;
}

double bind_pose_scale(const Scene& scene, const Domain& d) {
  if (d.skin < 0) return 1.0;
  std::vector<uint8_t> used(scene.skins[std::size_t(d.skin)].joints.size(), 0);
  for (std::size_t v = 0; v < d.joints.size(); ++v)
    for (int k = 0; k < kMaxInfluences; ++k)
      if (d.weights[v][k] > 0.0f && d.joints[v][k] < used.size()) used[d.joints[v][k]] = 1;
  const std::vector<glm::mat4> joints = joint_matrices(scene, d.skin, global_transforms(scene, rest_pose(scene)));
  double scale = 0.0;
  for (std::size_t j = 0; j < joints.size(); ++j)
    if (used[j]) scale = std::max(scale, stretch(joints[j]));
  // Within float noise of 1 (inverse bind matrices that invert the rest pose, the usual case) the
  // bind pose stays exactly the mesh as authored.
  return scale > 0.0 && std::isfinite(scale) && std::abs(scale - 1.0) > 1e-3 ? scale : 1.0;
}

}  // namespace pm::detail
