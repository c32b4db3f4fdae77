// Pose evaluation: node transforms from rest TRS or a clip at a time, and skinning matrices.
#pragma once
#include <vector>

#include <glm/glm.hpp>

#include "pm/scene.h"

namespace pm {

// Local TRS of every node, as animation targets see them.
struct LocalPose {
  std::vector<glm::vec3> translation;
  std::vector<glm::quat> rotation;
  std::vector<glm::vec3> scale;
};

// The rest pose: every node's own TRS.
LocalPose rest_pose(const Scene& scene);

// The rest pose overwritten by clip `clip` sampled at time `t` (seconds, clamped to the clip).
// LINEAR uses slerp for rotations, STEP holds, CUBICSPLINE is Hermite (glTF appendix).
LocalPose sample_clip(const Scene& scene, int clip, float t);

// World matrix of every node for a local pose (parents before children; matrix nodes keep
// their matrix).
std::vector<glm::mat4> global_transforms(const Scene& scene, const LocalPose& pose);

// Skinning matrix of every joint of `skin`: J_j = G(joint_j) * IBM_j.
std::vector<glm::mat4> joint_matrices(const Scene& scene, int skin, const std::vector<glm::mat4>& globals);

// Linear blend skinning of one point: sum_j w_j J_j [x;1]. Weights are used as given.
glm::vec3 skin_point(const std::vector<glm::mat4>& joints, const JointSet& j, const WeightSet& w,
                     int influences, const glm::vec3& x);

}  // namespace pm
