// Pose evaluation: clip sampling per the glTF animation rules, node hierarchy, skinning.
#include "pm/skeleton.h"

#include <algorithm>

#include <glm/gtc/matrix_transform.hpp>

namespace pm {
namespace {

glm::vec3 vec3_at(const std::vector<float>& v, size_t i) { return {v[i], v[i + 1], v[i + 2]}; }
glm::vec4 vec4_at(const std::vector<float>& v, size_t i) { return {v[i], v[i + 1], v[i + 2], v[i + 3]}; }

// glTF stores x y z w; glm::quat takes w first.
glm::quat to_quat(const glm::vec4& v) { return glm::quat(v.w, v.x, v.y, v.z); }

glm::quat normalized_or_identity(const glm::quat& q) {
  const float len = glm::length(q);
  return len > 0.0f ? q / len : glm::quat(1.0f, 0.0f, 0.0f, 0.0f);
}

// The channel's value at time t as 4 floats (the 4th unused for T and S).
glm::vec4 sample_channel(const Channel& ch, float t) {
  const size_t width = ch.path == AnimPath::kRotation ? 4 : 3;
  const bool cubic = ch.interpolation == Interpolation::kCubicSpline;
  const size_t stride = cubic ? 3 * width : width;
  const size_t offset = cubic ? width : 0;  // the value sits between the two tangents
  auto at = [&](size_t key, size_t part) {
    const size_t i = key * stride + part;
    return width == 4 ? vec4_at(ch.values, i) : glm::vec4(vec3_at(ch.values, i), 0.0f);
  };
  const size_t keys = ch.times.size();
  if (keys == 0 || ch.values.size() < keys * stride) return glm::vec4(0.0f);  // import rejects this
  if (t <= ch.times.front()) return at(0, offset);
  if (t >= ch.times.back()) return at(keys - 1, offset);
  // times[k] <= t < times[k + 1], so dt > 0 even with repeated key times.
  const size_t k = size_t(std::upper_bound(ch.times.begin(), ch.times.end(), t) - ch.times.begin()) - 1;
  const float dt = ch.times[k + 1] - ch.times[k];
  const float s = (t - ch.times[k]) / dt;
  switch (ch.interpolation) {
    case Interpolation::kStep: return at(k, offset);
    case Interpolation::kLinear:
      if (width == 4) {
        const glm::quat a = normalized_or_identity(to_quat(at(k, 0)));
        const glm::quat b = normalized_or_identity(to_quat(at(k + 1, 0)));
        const glm::quat q = normalized_or_identity(glm::slerp(a, b, s));  // glm takes the shortest path
        return {q.x, q.y, q.z, q.w};
      }
      return glm::mix(at(k, 0), at(k + 1, 0), s);
    case Interpolation::kCubicSpline: {
      // glTF appendix: Hermite with the stored tangents scaled by the key interval.
      const float s2 = s * s, s3 = s2 * s;
      const glm::vec4 p = (2 * s3 - 3 * s2 + 1) * at(k, width) + (s3 - 2 * s2 + s) * dt * at(k, 2 * width) +
                          (-2 * s3 + 3 * s2) * at(k + 1, width) + (s3 - s2) * dt * at(k + 1, 0);
      if (width == 4) {
        const glm::quat q = normalized_or_identity(to_quat(p));
        return {q.x, q.y, q.z, q.w};
      }
      return p;
    }
  }
  return at(k, offset);
}

glm::mat4 local_matrix(const Node& node, const LocalPose& pose, size_t i) {
  if (node.has_matrix) return node.matrix;
  return glm::translate(glm::mat4(1.0f), pose.translation[i]) * glm::mat4_cast(pose.rotation[i]) *
         glm::scale(glm::mat4(1.0f), pose.scale[i]);
}

}  // namespace

LocalPose rest_pose(const Scene& scene) {
  LocalPose pose;
  for (const Node& n : scene.nodes) {
    pose.translation.push_back(n.translation);
    pose.rotation.push_back(n.rotation);
    pose.scale.push_back(n.scale);
  }
  return pose;
}

LocalPose sample_clip(const Scene& scene, int clip, float t) {
  LocalPose pose = rest_pose(scene);
  const Clip& c = scene.clips.at(size_t(clip));
  t = std::clamp(t, c.start, std::max(c.start, c.end));
  for (const Channel& ch : c.channels) {
    if (ch.node < 0 || size_t(ch.node) >= scene.nodes.size()) continue;
    const glm::vec4 v = sample_channel(ch, t);
    const auto n = size_t(ch.node);
    switch (ch.path) {
      case AnimPath::kTranslation: pose.translation[n] = glm::vec3(v); break;
      case AnimPath::kRotation: pose.rotation[n] = normalized_or_identity(to_quat(v)); break;
      case AnimPath::kScale: pose.scale[n] = glm::vec3(v); break;
    }
  }
  return pose;
}

std::vector<glm::mat4> global_transforms(const Scene& scene, const LocalPose& pose) {
  const size_t n = scene.nodes.size();
  std::vector<glm::mat4> globals(n, glm::mat4(1.0f));
  // Walk up from each node to the first one already done, then fill that chain top-down: parents
  // come before children using the parent links alone, with no recursion, and a cycle in a
  // hand-built scene (import rejects them) ends the walk instead of looping.
  std::vector<char> done(n, 0);
  std::vector<size_t> chain;
  for (size_t i = 0; i < n; ++i) {
    chain.clear();
    for (size_t v = i; !done[v];) {
      done[v] = 1;
      chain.push_back(v);
      const int p = scene.nodes[v].parent;
      if (p < 0 || size_t(p) >= n) break;
      v = size_t(p);
    }
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      const Node& node = scene.nodes[*it];
      const bool has_parent = node.parent >= 0 && size_t(node.parent) < n;
      globals[*it] = (has_parent ? globals[size_t(node.parent)] : glm::mat4(1.0f)) * local_matrix(node, pose, *it);
    }
  }
  return globals;
}

std::vector<glm::mat4> joint_matrices(const Scene& scene, int skin, const std::vector<glm::mat4>& globals) {
  const Skin& s = scene.skins.at(size_t(skin));
  std::vector<glm::mat4> out(s.joints.size());
  for (size_t j = 0; j < s.joints.size(); ++j) out[j] = globals.at(size_t(s.joints[j])) * s.inverse_bind[j];
  return out;
}

glm::vec3 skin_point(const std::vector<glm::mat4>& joints, const JointSet& j, const WeightSet& w, int influences,
                     const glm::vec3& x) {
  const glm::vec4 p(x, 1.0f);
  glm::vec4 y(0.0f);
  for (int k = 0; k < std::min(influences, kMaxInfluences); ++k) {
    if (w[size_t(k)] == 0.0f || j[size_t(k)] >= joints.size()) continue;
    y += w[size_t(k)] * (joints[j[size_t(k)]] * p);
  }
  return glm::vec3(y);
}

}  // namespace pm
