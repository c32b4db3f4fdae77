// Connectivity and vertex kinds: which vertices may move, and how (see simplifier.h).
#include <algorithm>
#include <tuple>
#include <unordered_map>

#include "simplifier.h"

namespace pm::detail {

void Simplifier::init_mesh() {
  const std::size_t V = d_.positions.size(), F = d_.face_wedges.size();
  x_ = d_.positions;
  joints_ = d_.joints;
  weights_ = d_.weights;
  for (std::size_t v = 0; v < V; ++v)
    for (int k = 0; k < kMaxInfluences; ++k)
      if (weights_[v][k] > 0.0f && joints_[v][k] >= poses_[0].size())
        throw Failure("vertex " + std::to_string(v) + " uses joint " + std::to_string(joints_[v][k]) +
                      " but the skin has " + std::to_string(poses_[0].size()) + " joints");
  wedges_.resize(d_.wedges.size());
  wedge_vertex_.resize(d_.wedges.size());
  for (std::size_t i = 0; i < d_.wedges.size(); ++i) {
    const DomainWedge& w = d_.wedges[i];
    FullWedge& o = wedges_[i];
    o.position = glm::vec3(d_.positions[w.vertex]);
    o.normal = w.normal;
    o.uv = w.uv;
    o.attrs = w.attrs;
    o.joints = d_.joints[w.vertex];
    o.weights = d_.weights[w.vertex];
    o.primitive = w.primitive;
    wedge_vertex_[i] = w.vertex;
  }
  fw_ = d_.face_wedges;
  fv_.resize(F);
  face_alive_.assign(F, 1);
  vf_.assign(V, {});
  for (std::size_t f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) {
      fv_[f][k] = d_.wedges[fw_[f][k]].vertex;
      vf_[fv_[f][k]].push_back(uint32_t(f));
    }
  alive_.assign(V, 1);
  version_.assign(V, 0);
}

void Simplifier::classify() {
  const std::size_t V = x_.size();
  // Non-manifold or inconsistently oriented edges lock their vertices for good.
  std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> edges;  // faces, face of the first
  edges.reserve(fv_.size() * 2);
  topo_locked_.assign(V, 0);
  for (uint32_t f = 0; f < fv_.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      uint32_t u = fv_[f][k], v = fv_[f][(k + 1) % 3];
      auto& e = edges[edge_key(u, v)];
      if (e.first == 1) {
        const auto& g = fv_[e.second];
        for (int m = 0; m < 3; ++m)
          if (g[m] == u && g[(m + 1) % 3] == v) topo_locked_[u] = topo_locked_[v] = 1;  // same direction
      }
      if (e.first == 0) e.second = f;
      ++e.first;
    }
  for (auto& [key, e] : edges)
    if (e.first > 2) topo_locked_[key >> 32] = topo_locked_[key & 0xffffffffu] = 1;
  // One fan only: faces around v connected through edges at v (a bow-tie vertex is locked).
  std::vector<uint32_t> stack;
  for (uint32_t v = 0; v < V; ++v) {
    const std::vector<uint32_t>& faces = vf_[v];
    if (faces.empty() || topo_locked_[v]) continue;
    std::vector<uint8_t> seen(faces.size(), 0);
    stack.assign(1, 0);
    seen[0] = 1;
    std::size_t reached = 1;
    while (!stack.empty()) {
      uint32_t i = stack.back();
      stack.pop_back();
      for (uint32_t j = 0; j < faces.size(); ++j) {
        if (seen[j]) continue;
        bool shared = false;
        for (int m = 0; m < 3; ++m)
          for (int n = 0; n < 3; ++n)
            shared = shared || (fv_[faces[i]][m] == fv_[faces[j]][n] && fv_[faces[i]][m] != v);
        if (shared) {
          seen[j] = 1;
          ++reached;
          stack.push_back(j);
        }
      }
    }
    if (reached != faces.size()) topo_locked_[v] = 1;
  }
  kind_.resize(V);
  gkind_.resize(V);
  for (uint32_t v = 0; v < V; ++v) {
    std::tie(kind_[v], gkind_[v]) = classify_vertex(v);
  }
  for (uint32_t f = 0; f < fv_.size(); ++f)
    non_manifold_faces_ += topo_locked_[fv_[f][0]] || topo_locked_[fv_[f][1]] || topo_locked_[fv_[f][2]];
}

// Manifold: interior, no seam; Border: on one border chain; Seam: on one seam chain; else Locked.
// Both kinds at once: with uv seams (strict) and without (geometric).
std::pair<Kind, Kind> Simplifier::classify_vertex(uint32_t v) const {
  if (topo_locked_[v] || vf_[v].empty()) return {Kind::kLocked, Kind::kLocked};
  // (neighbour, face, wedge at v, wedge at the neighbour) for both edges of each face at v
  std::array<std::array<uint32_t, 4>, 64> edges;
  std::size_t n = 0;
  for (uint32_t f : vf_[v]) {
    int k = fv_[f][0] == v ? 0 : fv_[f][1] == v ? 1 : 2;
    for (int d : {1, 2}) {
      if (n == edges.size()) return {Kind::kLocked, Kind::kLocked};  // a vertex of degree > 32 stays as it is
      int o = (k + d) % 3;
      edges[n++] = {fv_[f][o], f, fw_[f][k], fw_[f][o]};
    }
  }
  std::sort(edges.begin(), edges.begin() + n);
  int border = 0, seam_uv = 0, seam_geom = 0;
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j < n && edges[j][0] == edges[i][0]) ++j;
    if (j - i == 1) {
      ++border;
    } else if (j - i == 2) {
      for (bool uv : {true, false})
        (uv ? seam_uv : seam_geom) += seam_between(edges[i][2], edges[i + 1][2], uv) ||
                                      seam_between(edges[i][3], edges[i + 1][3], uv);
    } else {
      return {Kind::kLocked, Kind::kLocked};
    }
    i = j;
  }
  auto kind = [&](int seam) {
    if (border == 0 && seam == 0) return Kind::kManifold;
    if (border == 2 && seam == 0) return Kind::kBorder;
    if (border == 0 && seam == 2) return Kind::kSeam;
    return Kind::kLocked;
  };
  return {kind(seam_uv), kind(seam_geom)};
}

Mode Simplifier::mode(uint32_t a, uint32_t b, uint32_t* fixed, bool uv) const {
  Kind ka = uv ? kind_[a] : gkind_[a], kb = uv ? kind_[b] : gkind_[b];
  if (ka == Kind::kLocked && kb == Kind::kLocked) return Mode::kIllegal;
  if (ka == Kind::kManifold && kb == Kind::kManifold) return Mode::kFree;
  if (ka == Kind::kManifold) { *fixed = b; return Mode::kFixed; }
  if (kb == Kind::kManifold) { *fixed = a; return Mode::kFixed; }
  // Both constrained: only along a border or seam edge of the matching kind.
  uint32_t faces[2];
  std::size_t count = 0;
  for (uint32_t f : vf_[a])
    if (fv_[f][0] == b || fv_[f][1] == b || fv_[f][2] == b) {
      if (count < 2) faces[count] = f;
      ++count;
    }
  bool border_edge = count == 1;
  bool seam_edge = false;
  if (count == 2) {
    for (int k = 0; k < 3; ++k)
      for (int m = 0; m < 3; ++m)
        if (fv_[faces[0]][k] == fv_[faces[1]][m] && (fv_[faces[0]][k] == a || fv_[faces[0]][k] == b) &&
            seam_between(fw_[faces[0]][k], fw_[faces[1]][m], uv))
          seam_edge = true;
  }
  auto along = [&](Kind k) { return (k == Kind::kBorder && border_edge) || (k == Kind::kSeam && seam_edge); };
  if (ka == Kind::kLocked) { *fixed = a; return along(kb) ? Mode::kFixed : Mode::kIllegal; }
  if (kb == Kind::kLocked) { *fixed = b; return along(ka) ? Mode::kFixed : Mode::kIllegal; }
  if (ka != kb) return Mode::kIllegal;
  return along(ka) ? Mode::kSegment : Mode::kIllegal;
}

void Simplifier::edge_faces(uint32_t a, uint32_t b, std::vector<uint32_t>* out) const {
  out->clear();
  for (uint32_t f : vf_[a])
    if (fv_[f][0] == b || fv_[f][1] == b || fv_[f][2] == b) out->push_back(f);
}

void Simplifier::neighbours(uint32_t v, std::vector<uint32_t>* out) const {
  out->clear();
  for (uint32_t f : vf_[v])
    for (int k = 0; k < 3; ++k)
      if (fv_[f][k] != v) out->push_back(fv_[f][k]);
  std::sort(out->begin(), out->end());
  out->erase(std::unique(out->begin(), out->end()), out->end());
}

}  // namespace pm::detail
