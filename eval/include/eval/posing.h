// Posing a skinned mesh in a frame, for evaluation: linear blend skinning on the CPU.
#pragma once
#include <vector>

#include "eval/metric.h"
#include "pm/lod_state.h"
#include "pm/poses.h"
#include "pm/scene.h"

namespace pm::eval {

// A simplified (or original) skinned mesh in the reference's bind space.
struct SkinnedMesh {
  std::vector<glm::vec3> positions;
  std::vector<JointSet> joints;
  std::vector<WeightSet> weights;
  int influences = 4;           // used slots of joints/weights
  std::vector<uint32_t> indices;
  // Morph targets: POSITION deltas per target per vertex, and each vertex's glTF mesh (whose
  // morph weights move it); empty without targets.
  std::vector<std::vector<glm::vec3>> targets;
  std::vector<int> mesh;
};

// Morph target weights per glTF mesh (those of the node the importer instanced it with) in one
// pose; an empty entry moves nothing.
using MorphWeights = std::vector<std::vector<float>>;
MorphWeights morph_weights(const Scene& scene, const PoseSpec& pose);

// The primitives of `scene` that use `skin`, concatenated (indices offset accordingly).
SkinnedMesh domain_mesh(const Scene& scene, int skin);

// The mesh of a progressive mesh at the cursor's level (all primitives).
SkinnedMesh level_mesh(const ProgressiveMesh& pm, const LodState& state);

// Positions after the morph (weights per glTF mesh), then skinning with `joint_matrices`
// (identity list = bind pose), in glTF order.
TriangleMesh pose(const SkinnedMesh& mesh, const std::vector<glm::mat4>& joint_matrices, const MorphWeights& morph = {});

}  // namespace pm::eval
