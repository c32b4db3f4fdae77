// Training poses: which skeleton configurations the builder measures its error in.
#pragma once
#include <string>
#include <vector>

#include "pm/scene.h"
#include "pm/skeleton.h"

namespace pm {

struct PoseSpec {
  // kMorph: the bind pose with morph target `target` at weight 1 (every mesh's), the others 0.
  enum class Kind { kBind, kFrame, kExtreme, kMorph };
  Kind kind = Kind::kBind;
  int clip = -1;       // kFrame: clip index
  float time = 0.0f;   // kFrame: seconds
  int joint = -1;      // kExtreme: skin joint index rotated, -1 = every joint at once
  int axis = 0;        // kExtreme: local axis 0=x 1=y 2=z
  float angle = 0.0f;  // kExtreme: radians (signed)
  int target = -1;     // kMorph: morph target index
};

struct PoseOptions {
  bool bind = true;           // the bind pose (every skinning matrix = identity)
  int frames_per_clip = 8;    // K frames per clip, evenly spread over [start, end]
  int extremes = 6;           // extreme poses: 6 = +-x, +-y, +-z applied to every joint at once;
                              // -1 = per joint, 6 per joint
  float extreme_degrees = 15.0f;
  int max_poses = 0;          // 0 = no cap; else frames are thinned to fit
  bool morphs = true;         // one kMorph pose per morph target of the skin's meshes
};

// The pose list for `skin` (bind first, then frames clip by clip, then extremes).
std::vector<PoseSpec> choose_poses(const Scene& scene, int skin, const PoseOptions& options);

// Skinning matrices of `skin` in `pose` (identity for every joint in the bind pose).
std::vector<glm::mat4> pose_joint_matrices(const Scene& scene, int skin, const PoseSpec& pose);

// Morph target weights of `node`'s mesh in `pose`: the node's defaults, a frame's weight channel
// for the node sampled at its time, or target `pose.target` alone. Empty without targets.
std::vector<float> pose_morph_weights(const Scene& scene, int node, const PoseSpec& pose);

// One line such as "bind + 8 frames of 'Run' + 6 extremes (30 deg)".
std::string describe_poses(const Scene& scene, const std::vector<PoseSpec>& poses);

}  // namespace pm
