// Posing a skinned mesh in a frame, for evaluation: linear blend skinning on the CPU.
#pragma once
#include <vector>

#include "eval/metric.h"
#include "pm/lod_state.h"
#include "pm/scene.h"

namespace pm::eval {

// A simplified (or original) skinned mesh in the reference's bind space.
struct SkinnedMesh {
  std::vector<glm::vec3> positions;
  std::vector<JointSet> joints;
  std::vector<WeightSet> weights;
  int influences = 4;           // used slots of joints/weights
  std::vector<uint32_t> indices;
};

// The primitives of `scene` that use `skin`, concatenated (indices offset accordingly).
SkinnedMesh domain_mesh(const Scene& scene, int skin);

// The mesh of a progressive mesh at the cursor's level (all primitives).
SkinnedMesh level_mesh(const ProgressiveMesh& pm, const LodState& state);

// Positions after skinning with `joint_matrices` (identity list = bind pose).
TriangleMesh pose(const SkinnedMesh& mesh, const std::vector<glm::mat4>& joint_matrices);

}  // namespace pm::eval
