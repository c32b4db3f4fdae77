// Training poses: the bind pose, frames sampled from the clips, and extreme joint rotations that
// no clip may contain but a user's animation might.
#include "pm/poses.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <sstream>

namespace pm {
namespace {

// Nodes whose motion moves the skin: its joints and their ancestors.
std::vector<char> skin_drivers(const Scene& scene, int skin) {
  std::vector<char> drives(scene.nodes.size(), 0);
  for (int j : scene.skins[size_t(skin)].joints)
    for (int v = j; v >= 0 && size_t(v) < scene.nodes.size() && !drives[size_t(v)]; v = scene.nodes[size_t(v)].parent)
      drives[size_t(v)] = 1;
  return drives;
}

// `keep` items of `items` spread evenly (the middle of each of `keep` equal runs).
std::vector<PoseSpec> thin(const std::vector<PoseSpec>& items, size_t keep) {
  if (items.size() <= keep) return items;
  std::vector<PoseSpec> out;
  for (size_t i = 0; i < keep; ++i) out.push_back(items[(2 * i + 1) * items.size() / (2 * keep)]);
  return out;
}

// The six rotations +-x, +-y, +-z of one joint (or every joint when joint = -1).
void add_extremes(std::vector<PoseSpec>& out, int joint, int count, float radians) {
  for (int k = 0; k < count; ++k) {
    PoseSpec p;
    p.kind = PoseSpec::Kind::kExtreme;
    p.joint = joint;
    p.axis = k / 2;
    p.angle = k % 2 == 0 ? radians : -radians;
    out.push_back(p);
  }
}

// A weights channel at time t: `width` values (glTF sampling; no normalisation).
std::vector<float> sample_weights(const Channel& ch, std::size_t width, float t) {
  const bool cubic = ch.interpolation == Interpolation::kCubicSpline;
  const std::size_t stride = cubic ? 3 * width : width, offset = cubic ? width : 0, keys = ch.times.size();
  std::vector<float> out(width, 0.0f);
  if (keys == 0 || ch.values.size() < keys * stride) return out;  // import rejects this
  auto at = [&](std::size_t key, std::size_t part, std::size_t i) { return ch.values[key * stride + part + i]; };
  std::size_t k = 0;
  float s = 0.0f, dt = 0.0f;
  if (t >= ch.times.back()) {
    k = keys - 1;
  } else if (t > ch.times.front()) {
    k = std::size_t(std::upper_bound(ch.times.begin(), ch.times.end(), t) - ch.times.begin()) - 1;
    dt = ch.times[k + 1] - ch.times[k];
    s = (t - ch.times[k]) / dt;
  }
  for (std::size_t i = 0; i < width; ++i) {
    if (s == 0.0f || ch.interpolation == Interpolation::kStep) {
      out[i] = at(k, offset, i);
    } else if (!cubic) {
      out[i] = (1.0f - s) * at(k, 0, i) + s * at(k + 1, 0, i);
    } else {
      const float s2 = s * s, s3 = s2 * s;
      out[i] = (2 * s3 - 3 * s2 + 1) * at(k, width, i) + (s3 - 2 * s2 + s) * dt * at(k, 2 * width, i) +
               (-2 * s3 + 3 * s2) * at(k + 1, width, i) + (s3 - s2) * dt * at(k + 1, 0, i);
    }
  }
  return out;
}

// Morph targets of the meshes skinned by `skin` (the largest count), and the nodes instancing them.
std::size_t skin_targets(const Scene& scene, int skin, std::vector<char>* nodes) {
  std::size_t targets = 0;
  nodes->assign(scene.nodes.size(), 0);
  for (const Primitive& p : scene.primitives) {
    if (p.skin != skin) continue;
    std::size_t count = 0;
    for (const VertexAttribute& a : p.attributes) count = std::max(count, std::size_t(a.target + 1));
    targets = std::max(targets, count);
    if (count > 0 && p.node >= 0 && std::size_t(p.node) < nodes->size()) (*nodes)[std::size_t(p.node)] = 1;
  }
  return targets;
}

}  // namespace

std::vector<float> pose_morph_weights(const Scene& scene, int node, const PoseSpec& pose) {
  if (node < 0 || std::size_t(node) >= scene.nodes.size()) return {};
  std::vector<float> weights = scene.nodes[std::size_t(node)].weights;
  if (pose.kind == PoseSpec::Kind::kMorph) {
    std::fill(weights.begin(), weights.end(), 0.0f);
    if (pose.target >= 0 && std::size_t(pose.target) < weights.size()) weights[std::size_t(pose.target)] = 1.0f;
  } else if (pose.kind == PoseSpec::Kind::kFrame && pose.clip >= 0 && std::size_t(pose.clip) < scene.clips.size()) {
    const Clip& clip = scene.clips[std::size_t(pose.clip)];
    const float t = std::clamp(pose.time, clip.start, std::max(clip.start, clip.end));
    for (const Channel& ch : clip.weight_channels)
      if (ch.node == node && !ch.times.empty()) {
        const bool cubic = ch.interpolation == Interpolation::kCubicSpline;
        const std::size_t width = ch.values.size() / ch.times.size() / (cubic ? 3 : 1);
        weights = sample_weights(ch, width, t);
      }
  }
  return weights;
}

std::vector<PoseSpec> choose_poses(const Scene& scene, int skin, const PoseOptions& options) {
  const PoseSpec bind;
  if (skin < 0 || size_t(skin) >= scene.skins.size()) return {bind};  // a static mesh has one shape

  std::vector<std::vector<PoseSpec>> clip_frames;
  const std::vector<char> drives = skin_drivers(scene, skin);
  std::vector<char> morphed;
  const std::size_t targets = skin_targets(scene, skin, &morphed);
  for (size_t c = 0; c < scene.clips.size(); ++c) {
    const Clip& clip = scene.clips[c];
    const bool moves_skin = std::any_of(clip.channels.begin(), clip.channels.end(), [&](const Channel& ch) {
      return ch.node >= 0 && size_t(ch.node) < drives.size() && drives[size_t(ch.node)];
    }) || std::any_of(clip.weight_channels.begin(), clip.weight_channels.end(), [&](const Channel& ch) {
      return ch.node >= 0 && size_t(ch.node) < morphed.size() && morphed[size_t(ch.node)];
    });
    if (!moves_skin) continue;  // its frames would all be the rest pose
    // A clip of one instant has one distinct frame.
    const int k = clip.end > clip.start ? std::max(options.frames_per_clip, 0) : std::min(options.frames_per_clip, 1);
    std::vector<PoseSpec>& frames = clip_frames.emplace_back();
    for (int i = 0; i < k; ++i) {
      PoseSpec p;
      p.kind = PoseSpec::Kind::kFrame;
      p.clip = int(c);
      // Midpoints of K equal intervals: inside the clip, never both of its (often equal) ends.
      p.time = clip.start + (float(i) + 0.5f) * (clip.end - clip.start) / float(k);
      frames.push_back(p);
    }
  }

  // 6 (or fewer, taking +x -x +y -y +z -z in order) poses each rotating every joint; -1: per joint.
  std::vector<PoseSpec> extremes;
  const float radians = options.extreme_degrees * std::numbers::pi_v<float> / 180.0f;
  if (options.extremes < 0) {
    for (size_t j = 0; j < scene.skins[size_t(skin)].joints.size(); ++j) add_extremes(extremes, int(j), 6, radians);
  } else {
    add_extremes(extremes, -1, std::min(options.extremes, 6), radians);
  }

  std::vector<PoseSpec> morphs;
  for (std::size_t k = 0; options.morphs && k < targets; ++k) {
    PoseSpec p;
    p.kind = PoseSpec::Kind::kMorph;
    p.target = int(k);
    morphs.push_back(p);
  }

  size_t frame_count = 0;
  for (const auto& frames : clip_frames) frame_count += frames.size();
  const size_t fixed = (options.bind ? 1 : 0) + morphs.size();  // never thinned
  if (options.max_poses > 0) {
    // Thin frames first (neighbouring frames are alike), then extremes; the bind pose stays.
    // Frames are shared out round-robin so that every clip keeps some while the cap allows.
    const size_t cap = std::max(size_t(options.max_poses), fixed) - fixed;
    const size_t frame_cap = std::min(frame_count, cap > extremes.size() ? cap - extremes.size() : 0);
    std::vector<size_t> keep(clip_frames.size(), 0);
    for (size_t given = 0; given < frame_cap;)
      for (size_t c = 0; c < clip_frames.size() && given < frame_cap; ++c)
        if (keep[c] < clip_frames[c].size()) ++keep[c], ++given;
    for (size_t c = 0; c < clip_frames.size(); ++c) clip_frames[c] = thin(clip_frames[c], keep[c]);
    frame_count = frame_cap;
    extremes = thin(extremes, cap - frame_count);
  }
  std::vector<PoseSpec> poses;
  if (options.bind) poses.push_back(bind);
  for (const auto& frames : clip_frames) poses.insert(poses.end(), frames.begin(), frames.end());
  poses.insert(poses.end(), extremes.begin(), extremes.end());
  poses.insert(poses.end(), morphs.begin(), morphs.end());
  if (poses.empty()) poses.push_back(bind);  // the builder needs at least one pose
  return poses;
}

std::vector<glm::mat4> pose_joint_matrices(const Scene& scene, int skin, const PoseSpec& pose) {
  const Skin& s = scene.skins.at(size_t(skin));
  switch (pose.kind) {
    case PoseSpec::Kind::kBind:
    case PoseSpec::Kind::kMorph: return std::vector<glm::mat4>(s.joints.size(), glm::mat4(1.0f));
    case PoseSpec::Kind::kFrame:
      return joint_matrices(scene, skin, global_transforms(scene, sample_clip(scene, pose.clip, pose.time)));
    case PoseSpec::Kind::kExtreme: break;
  }
  // Rotate about the joint's own local axis (post-multiplied), children following. A node given
  // by a matrix is not posed through TRS, so its matrix gets the rotation in a copy of the nodes.
  Scene skeleton;
  skeleton.nodes = scene.nodes;
  LocalPose local = rest_pose(scene);
  glm::vec3 axis(0.0f);
  axis[std::clamp(pose.axis, 0, 2)] = 1.0f;
  const glm::quat turn = glm::angleAxis(pose.angle, axis);
  for (size_t j = 0; j < s.joints.size(); ++j) {
    if (pose.joint >= 0 && size_t(pose.joint) != j) continue;
    const auto n = size_t(s.joints[j]);
    Node& node = skeleton.nodes[n];
    if (node.has_matrix)
      node.matrix = node.matrix * glm::mat4_cast(turn);
    else
      local.rotation[n] = local.rotation[n] * turn;
  }
  return joint_matrices(scene, skin, global_transforms(skeleton, local));
}

std::string describe_poses(const Scene& scene, const std::vector<PoseSpec>& poses) {
  if (poses.empty()) return "no poses";
  int binds = 0, extremes = 0, morphs = 0;
  bool per_joint = false;
  float degrees = 0.0f;
  std::map<int, int> frames;  // clip -> frame count
  for (const PoseSpec& p : poses) {
    switch (p.kind) {
      case PoseSpec::Kind::kBind: ++binds; break;
      case PoseSpec::Kind::kFrame: ++frames[p.clip]; break;
      case PoseSpec::Kind::kExtreme:
        ++extremes;
        per_joint |= p.joint >= 0;
        degrees = std::max(degrees, std::abs(p.angle) * 180.0f / std::numbers::pi_v<float>);
        break;
      case PoseSpec::Kind::kMorph: ++morphs; break;
    }
  }
  std::vector<std::string> parts;
  if (binds) parts.push_back(binds == 1 ? "bind" : std::to_string(binds) + " x bind");
  if (!frames.empty()) {
    int total = 0, first = frames.begin()->second;
    bool uniform = true;
    for (const auto& [clip, count] : frames) {
      total += count;
      uniform &= count == first;
    }
    std::ostringstream s;
    if (frames.size() == 1) {
      const int clip = frames.begin()->first;
      const bool named = clip >= 0 && size_t(clip) < scene.clips.size() && !scene.clips[size_t(clip)].name.empty();
      s << total << (total == 1 ? " frame" : " frames") << " x 1 clip";
      if (named) s << " ('" << scene.clips[size_t(clip)].name << "')";
    } else if (uniform) {
      s << first << (first == 1 ? " frame" : " frames") << " x " << frames.size() << " clips";
    } else {
      s << total << " frames over " << frames.size() << " clips";
    }
    parts.push_back(s.str());
  }
  if (extremes) {
    std::ostringstream s;
    s << extremes << (extremes == 1 ? " extreme (" : " extremes (") << std::lround(degrees) << " deg"
      << (per_joint ? ", per joint)" : ")");
    parts.push_back(s.str());
  }
  if (morphs) parts.push_back(std::to_string(morphs) + (morphs == 1 ? " morph target" : " morph targets"));
  std::string line;
  for (const std::string& part : parts) line += (line.empty() ? "" : " + ") + part;
  return line + " = " + std::to_string(poses.size()) + (poses.size() == 1 ? " pose" : " poses");
}

}  // namespace pm
