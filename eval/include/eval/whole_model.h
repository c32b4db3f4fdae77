// A model of several domains (rigid parts on nodes, skinned parts on their skins) evaluated as
// one mesh: every part in one joint space, skin k's joints first (at an offset each), then one
// joint per node that carries a static mesh, whose matrix is that node's world matrix.
#pragma once
#include <cstddef>
#include <vector>

#include "eval/posing.h"
#include "eval/quality.h"
#include "pm/progressive_mesh.h"
#include "pm/scene.h"

namespace pm::eval {

class WholeModel {
 public:
  explicit WholeModel(const Scene& scene);

  // More than one domain: several skins, or static meshes beside a skin, or several static meshes.
  bool multi_part() const { return parts_ > 1; }
  std::size_t joint_count() const { return joints_; }

  // Scene primitive `index` (skinned or static) with its joints in the model's joint space;
  // `positions` etc. as stored (bind space or the mesh's own units).
  SkinnedMesh primitive(const Scene& scene, std::size_t index) const;
  // Every instanced primitive, concatenated.
  SkinnedMesh mesh(const Scene& scene) const;
  // A progressive mesh of that scene at `level`, in the model's joint space.
  SkinnedMesh domain(const Scene& scene, const ProgressiveMesh& pm, std::size_t level) const;

  // The model's joint matrices for node world matrices `globals` (one per scene node).
  std::vector<glm::mat4> pose(const Scene& scene, const std::vector<glm::mat4>& globals) const;
  // `poses` (made for one skin, with their node globals) for the whole model; an empty globals
  // list (the bind pose) is the rest pose.
  std::vector<EvalPose> poses(const Scene& scene, std::vector<EvalPose> poses) const;

 private:
  SkinnedMesh remap(const Primitive& p, SkinnedMesh m) const;
  std::vector<std::size_t> skin_offset_;  // per skin
  std::vector<int> node_joint_;           // per scene node: its model joint, -1 if none
  std::vector<int> static_nodes_;         // model joint - static base -> node
  std::size_t joints_ = 0, parts_ = 0;
};

// RESULT's node world matrices in a pose of ORIGINAL (`original_globals`): a node whose name
// ORIGINAL has (its first node of that name) is placed where ORIGINAL's is; any other follows its
// parent by its own rest transform. Poses another tool's output (re-parented, renumbered) with
// ORIGINAL's animation.
std::vector<glm::mat4> driven_globals(const Scene& original, const Scene& result,
                                      const std::vector<glm::mat4>& original_globals);

// A method's meshes of the whole model at each fraction of its triangles. skelpm methods build
// every domain once and take one model level per fraction (one budget over the whole model,
// SplitOrder::level_with_fraction), or, with `one_ratio_per_domain`, each domain's smallest level
// with the fraction of its own triangles; the baselines simplify each primitive on its own to
// round(fraction x its triangles).
MethodMeshes simplify_whole(const Scene& scene, const WholeModel& whole, Method method,
                            const std::vector<double>& fractions, bool one_ratio_per_domain = false);

}  // namespace pm::eval
