// Domains: the primitives that share a skin, welded by position (and skin weights) so their
// connectivity is one surface, with every distinct corner attribute set kept as a wedge.
#include <algorithm>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include "build_internal.h"

namespace pm::detail {
namespace {

template <class T>
void append_bytes(std::string& key, const T& value) {
  key.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

// Numbers distinct byte strings (the welding keys) in the order they first come: open addressing
// over the numbers, the keys kept back to back in blocks of 64 KiB (one arena of megabytes, once
// freed, raised glibc's mmap threshold: the 60k-triangle build peaked at 153 MB, not 145 MB).
// `most`: at most this many keys are ever inserted.
class KeyNumbers {
 public:
  explicit KeyNumbers(std::size_t most) {
    std::size_t size = 16;
    while (size < 2 * most) size *= 2;  // at most half full: probes stay short
    slots_.assign(size, kEmpty);
    keys_.reserve(most);
  }

  // The number of an earlier equal key, else the next number; and whether the key is new.
  std::pair<uint32_t, bool> insert(std::string_view key) {
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t i = std::hash<std::string_view>{}(key) & mask;; i = (i + 1) & mask) {
      const uint32_t n = slots_[i];
      if (n == kEmpty) {
        slots_[i] = uint32_t(keys_.size());
        keys_.push_back(store(key));
        return {slots_[i], true};
      }
      if (keys_[n] == key) return {n, false};
    }
  }

 private:
  static constexpr uint32_t kEmpty = 0xffffffffu;
  static constexpr std::size_t kBlock = 64 << 10;

  std::string_view store(std::string_view key) {
    if (blocks_.empty() || used_ + key.size() > block_size_) {
      block_size_ = std::max(kBlock, key.size());
      blocks_.push_back(std::make_unique_for_overwrite<char[]>(block_size_));
      used_ = 0;
    }
    char* at = blocks_.back().get() + used_;
    std::memcpy(at, key.data(), key.size());
    used_ += key.size();
    return std::string_view(at, key.size());
  }

  std::vector<uint32_t> slots_;
  std::vector<std::unique_ptr<char[]>> blocks_;
  std::size_t block_size_ = 0, used_ = 0;  // of the last block
  std::vector<std::string_view> keys_;     // key n
};

}  // namespace

void prune_influences(JointSet& joints, WeightSet& weights, int limit) {
  std::array<std::pair<float, uint16_t>, kMaxInfluences> pairs{};
  int n = 0;
  for (int i = 0; i < kMaxInfluences; ++i) {
    if (!(weights[i] > 0.0f)) continue;
    int found = -1;
    for (int k = 0; k < n; ++k)
      if (pairs[k].second == joints[i]) found = k;
    if (found >= 0)
      pairs[found].first += weights[i];  // the same joint listed twice counts once
    else
      pairs[n++] = {weights[i], joints[i]};
  }
  // Largest first, ties by joint id (insertion sort: at most kMaxInfluences entries).
  for (int i = 1; i < n; ++i)
    for (int k = i; k > 0; --k) {
      const auto& x = pairs[k];
      const auto& y = pairs[k - 1];
      if (x.first > y.first || (x.first == y.first && x.second < y.second))
        std::swap(pairs[k], pairs[k - 1]);
      else
        break;
    }
  n = std::min(n, limit);
  double sum = 0.0;
  for (int k = 0; k < n; ++k) sum += pairs[k].first;
  joints.fill(0);
  weights.fill(0.0f);
  if (n == 0 || !(sum > 0.0)) {
    weights[0] = 1.0f;
    return;
  }
  float rest = 0.0f;
  for (int k = 1; k < n; ++k) {
    joints[k] = pairs[k].second;
    weights[k] = float(pairs[k].first / sum);
    rest += weights[k];
  }
  // The largest weight takes the remainder so the float sum is 1 as exactly as floats allow.
  joints[0] = pairs[0].second;
  weights[0] = 1.0f - rest;
}

std::vector<Domain> make_domains(const Scene& scene) {
  // Skinned primitives group by skin; static ones by mesh.
  std::map<std::pair<int, int>, std::vector<int>> groups;
  for (int i = 0; i < int(scene.primitives.size()); ++i) {
    const Primitive& p = scene.primitives[i];
    if (p.indices.empty() || p.positions.empty()) continue;
    groups[p.skin >= 0 ? std::make_pair(p.skin, -1) : std::make_pair(-1, p.mesh)].push_back(i);
  }

  std::vector<Domain> domains;
  for (auto& [key, prims] : groups) {
    Domain d;
    d.skin = key.first;
    d.primitives = prims;
    if (prims.size() > 0xffff) throw Failure("too many primitives in one skin (more than 65535)");
    for (int pi : prims) {
      const Primitive& p = scene.primitives[pi];
      d.has_normals = d.has_normals || !p.normals.empty();
      d.has_uvs = d.has_uvs || !p.uvs.empty();
      d.influence_sets = std::max(d.influence_sets, p.influence_sets);
    }
    if (d.skin >= 0) d.influence_sets = std::max(d.influence_sets, 1);
    std::vector<const Primitive*> members;
    for (int pi : prims) members.push_back(&scene.primitives[pi]);
    d.attributes = attribute_layout(members);
    // Static meshes use one implicit joint whose matrix is the identity in every pose.
    d.influence_limit = d.skin >= 0 ? 4 * d.influence_sets : 1;

    // Vertices and wedges are told apart by their bytes; the keys are built in two buffers
    // reused from vertex to vertex.
    std::size_t corners = 0;
    for (int pi : prims) corners += scene.primitives[pi].positions.size();
    KeyNumbers vertex_of(corners), wedge_of(corners);
    std::string vkey, wkey;
    for (std::size_t slot = 0; slot < prims.size(); ++slot) {
      const Primitive& p = scene.primitives[prims[slot]];
      std::vector<uint32_t> local(p.positions.size());
      const std::vector<int> sources = attribute_sources(d.attributes, p);
      for (std::size_t v = 0; v < p.positions.size(); ++v) {
        JointSet joints{};
        WeightSet weights{};
        weights[0] = 1.0f;
        if (d.skin >= 0 && v < p.joints.size() && v < p.weights.size()) {
          joints = p.joints[v];
          weights = p.weights[v];
        }
        prune_influences(joints, weights, d.influence_limit);
        std::vector<float> attrs = gather_attributes(d.attributes, p, sources, v);
        vkey.clear();
        append_bytes(vkey, p.positions[v]);
        append_bytes(vkey, joints);
        append_bytes(vkey, weights);
        for (float x : position_deltas(d.attributes, attrs)) append_bytes(vkey, x);  // a morph moves the vertex
        const auto [vertex, vnew] = vertex_of.insert(vkey);
        if (vnew) {
          d.positions.push_back(glm::dvec3(p.positions[v]));
          d.joints.push_back(joints);
          d.weights.push_back(weights);
        }
        DomainWedge w;
        w.vertex = vertex;
        w.primitive = uint16_t(slot);
        if (!p.normals.empty()) w.normal = p.normals[v];
        if (!p.uvs.empty()) w.uv = p.uvs[v];
        wkey.assign(vkey);
        append_bytes(wkey, w.primitive);
        append_bytes(wkey, w.normal);
        append_bytes(wkey, w.uv);
        for (float x : attrs) append_bytes(wkey, x);
        w.attrs = std::move(attrs);
        const auto [wedge, wnew] = wedge_of.insert(wkey);
        if (wnew) d.wedges.push_back(w);
        local[v] = wedge;
      }
      for (std::size_t t = 0; t + 2 < p.indices.size(); t += 3) {
        std::array<uint32_t, 3> f{local[p.indices[t]], local[p.indices[t + 1]], local[p.indices[t + 2]]};
        uint32_t a = d.wedges[f[0]].vertex, b = d.wedges[f[1]].vertex, c = d.wedges[f[2]].vertex;
        if (a == b || b == c || a == c) {
          ++d.degenerate_dropped;  // no area in any pose: nothing to draw or simplify
          continue;
        }
        d.face_wedges.push_back(f);
      }
    }
    if (!d.face_wedges.empty()) domains.push_back(std::move(d));
  }
  return domains;
}

}  // namespace pm::detail
