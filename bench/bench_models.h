// Models for the benchmarks: the repository's hand or a tests/data/models file by name, and a
// subdivided copy for scaling checks.
#pragma once
#include <map>
#include <stdexcept>
#include <string>

#include "pm/gltf_import.h"

namespace pm::bench {

inline pm::Scene load_model(const std::string& name) {
  std::string path = name == "hand" ? std::string(PM_SOURCE_DIR) + "/assets/hand.glb"
                                    : std::string(PM_TEST_MODELS) + "/" + name + ".glb";
  auto scene = pm::load_scene(path);
  if (!scene) throw std::runtime_error(scene.error().message);
  return std::move(*scene);
}

// Each triangle split in four at its edge midpoints (weights and uvs interpolated): the same
// shape with 4x the triangles, for the scaling checks.
inline pm::Scene subdivided(const pm::Scene& in) {
  pm::Scene out = in;
  for (pm::Primitive& p : out.primitives) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      uint32_t m = uint32_t(p.positions.size());
      p.positions.push_back(0.5f * (p.positions[a] + p.positions[b]));
      if (!p.normals.empty()) p.normals.push_back(glm::normalize(p.normals[a] + p.normals[b]));
      if (!p.uvs.empty()) p.uvs.push_back(0.5f * (p.uvs[a] + p.uvs[b]));
      if (!p.weights.empty()) {
        pm::JointSet j{};
        pm::WeightSet w{};
        int n = 0;
        for (uint32_t v : {a, b})
          for (int k = 0; k < pm::kMaxInfluences; ++k) {
            if (p.weights[v][k] <= 0.0f) continue;
            int m2 = 0;
            while (m2 < n && j[m2] != p.joints[v][k]) ++m2;
            if (m2 == n && n < pm::kMaxInfluences) j[n++] = p.joints[v][k];
            if (m2 < pm::kMaxInfluences) w[m2] += 0.5f * p.weights[v][k];
          }
        p.joints.push_back(j);
        p.weights.push_back(w);
      }
      mid.emplace(key, m);
      return m;
    };
    std::vector<uint32_t> idx;
    for (std::size_t t = 0; t + 2 < p.indices.size(); t += 3) {
      uint32_t a = p.indices[t], b = p.indices[t + 1], c = p.indices[t + 2];
      uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      idx.insert(idx.end(), {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca});
    }
    p.indices = std::move(idx);
  }
  return out;
}

}  // namespace pm::bench
