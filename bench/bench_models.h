// Models for the benchmarks: the repository's hand or a tests/data/models file by name, and a
// subdivided copy for scaling checks.
#pragma once
#include <array>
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

// A static n x n grid of squares (2 n^2 triangles) in the plane z = 0, heights jittered by
// `noise` x the cell size (0: exactly flat, every collapse cost zero: ties everywhere).
inline pm::Scene flat_grid(int n, float noise = 0.0f) {
  pm::Scene scene;
  pm::Primitive p;
  p.mesh = 0;
  p.index = 0;
  uint32_t seed = 12345;
  auto jitter = [&] {
    seed = seed * 1664525u + 1013904223u;
    return noise * (float(seed >> 8) / float(1u << 24) - 0.5f) / float(n);
  };
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) p.positions.push_back({float(x) / n, float(y) / n, jitter()});
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      uint32_t a = uint32_t(y * (n + 1) + x), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
      p.indices.insert(p.indices.end(), {a, b, d, a, d, c});
    }
  scene.primitives.push_back(std::move(p));
  return scene;
}

// A closed box, each side an n x n grid: six coplanar regions meeting at sharp edges.
inline pm::Scene grid_box(int n) {
  pm::Scene scene;
  pm::Primitive p;
  p.mesh = 0;
  p.index = 0;
  std::map<std::array<int, 3>, uint32_t> ids;  // lattice point -> vertex, so the sides weld
  auto vertex = [&](std::array<int, 3> q) {
    auto [it, fresh] = ids.emplace(q, uint32_t(p.positions.size()));
    if (fresh) p.positions.push_back(glm::vec3(q[0], q[1], q[2]) / float(n));
    return it->second;
  };
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side)
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          auto at = [&](int u, int v) {
            std::array<int, 3> q{};
            q[axis] = side * n;
            q[(axis + 1) % 3] = u;
            q[(axis + 2) % 3] = v;
            return vertex(q);
          };
          uint32_t a = at(i, j), b = at(i + 1, j), c = at(i, j + 1), d = at(i + 1, j + 1);
          if (side == 1)
            p.indices.insert(p.indices.end(), {a, b, d, a, d, c});
          else
            p.indices.insert(p.indices.end(), {a, d, b, a, c, d});
        }
  scene.primitives.push_back(std::move(p));
  return scene;
}

}  // namespace pm::bench
